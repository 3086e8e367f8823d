#!/usr/bin/env python3
"""Why parts miss the bars: for a results folder of run.py, each missed bar split by what
hexsculpt's own report says about the part, so that a change can aim at the commonest cause.

    python causes.py OUT [--half tune|test|all] [--timeout S]

Causes read from the report (PART.report.json):
- curves left out: the assignment found no chain of mesh edges for some CAD curve;
- corners left out: some CAD corner got no node (too close to another, or no free node);
- far boundary: some of the mesh's boundary is more than a cell from the surface;
- smoothing time: the share of the run spent smoothing;
- frame: the share of the planar area the grid's frame aligns.
"""
import argparse
import json
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import table  # noqa: E402


def diagnose(out, r):
    path = os.path.join(out, r["name"] + ".report.json")
    if not os.path.exists(path):
        return None
    rep = json.load(open(path))
    a, h = rep["assignment"] or dict(curves=0, curves_chained=0, corners=0, corners_placed=0), rep["grid"]["cell_size"]
    stages = {s["stage"]: s["seconds"] for s in rep["stages"]}
    planar = rep["frame"]["planar_area"]
    return dict(curves_left=a["curves"] - a["curves_chained"], corners_left=a["corners"] - a["corners_placed"],
                far=rep["fidelity"]["mesh_to_surface"] / h, far_input=rep["fidelity"]["surface_to_mesh"] / h,
                smooth_share=stages.get("smooth", 0) / max(rep["total_seconds"], 1e-9),
                aligned=rep["frame"]["aligned_area"] / planar if planar > 0 else None,
                released=rep["smoothing"]["released_to_free"], hexes=rep["quality"]["hexes"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--half", default="all")
    ap.add_argument("--timeout", type=float, help="seconds over which a part counts as not meshed")
    a = ap.parse_args()
    rs = [json.load(open(os.path.join(a.out, f))) for f in sorted(os.listdir(a.out)) if f.endswith(".result.json")]
    rs = [table.within(r, a.timeout) if a.timeout else r for r in rs]
    rs = [r for r in rs if a.half == "all" or r["half"] == a.half]
    meshed = [r for r in rs if table.status(r) == "meshed"]
    timeouts = [r for r in rs if r["exit"] == "timeout"]
    print(f"{len(rs)} parts, {len(meshed)} meshed and checked, {len(timeouts)} over the time limit")
    diag = {r["name"]: diagnose(a.out, r) for r in meshed}
    for bar in ("inverted", "min_sj", "mean_sj", "hausdorff", "curve", "corner", "time"):
        miss = [r for r in meshed if bar in table.misses(r) and diag[r["name"]]]
        if not miss:
            continue
        d = [diag[r["name"]] for r in miss]
        fams = {}
        for r in miss:
            fams[r["family"]] = fams.get(r["family"], 0) + 1
        print(f"{bar}: {len(miss)} parts miss it ({', '.join(f'{k} {v}' for k, v in sorted(fams.items()))})")
        print(f"  curves left out on {sum(x['curves_left'] > 0 for x in d)}, corners left out on "
              f"{sum(x['corners_left'] > 0 for x in d)}, boundary over a cell from the surface on "
              f"{sum(x['far'] > 1 for x in d)}, the input over a cell from the mesh on "
              f"{sum(x['far_input'] > 1 for x in d)}, nodes let off the surface on {sum(x['released'] > 0 for x in d)}")
        al = [x["aligned"] for x in d if x["aligned"] is not None]
        ok = [diag[r["name"]]["aligned"] for r in meshed if bar not in table.misses(r) and diag[r["name"]]
              and diag[r["name"]]["aligned"] is not None]
        if al and ok:
            print(f"  planar area the frame aligns: median {statistics.median(al):.2f} where missed, "
                  f"{statistics.median(ok):.2f} where met")
        print(f"  smoothing's share of the run: median {statistics.median(x['smooth_share'] for x in d):.2f}")


if __name__ == "__main__":
    main()
