#!/usr/bin/env python3
"""The corpus table: from per-part results (run.py), the distribution of each measure and how many
parts meet each bar, per half and per family, and the worst parts.

    python table.py OUT/summary.json [--markdown]   # print the table of an earlier run again
    python table.py OUT [--markdown] [--timeout S]  # or summarise its results folder anew

The bars are the project's, on any closed CAD solid at the default size: no inverted hex, minimum
scaled Jacobian at least 0.3 (0.5 on smooth parts, those with no sharp edge), mean at least 0.9,
Hausdorff distance at most 0.1 % of the diagonal, at least 99 % of sharp-curve samples within
0.1 h of a mesh edge, every CAD corner on a node, at most 15 s.
"""
import json
import sys

BARS = dict(min_sj=0.3, min_sj_smooth=0.5, mean_sj=0.9, hausdorff_rel=1e-3, curve=0.99, corner=1.0, seconds=15.0)


def check_numbers(c):
    """The measures the table reads from one check_mesh.py JSON."""
    sj, fid, feat = c.get("scaled_jacobian") or {}, c.get("fidelity") or {}, c.get("features") or {}
    conf = c.get("conformity") or {}
    return dict(hexes=c.get("hexes"), min_sj=sj.get("min"), mean_sj=sj.get("mean"), p1_sj=sj.get("p1"),
                inverted=(sj.get("count_below_0") or 0) + (sj.get("degenerate") or 0),
                below_0_3=sj.get("count_below_0_3"), hausdorff_rel=fid.get("hausdorff_rel"),
                volume_ratio=(c.get("volume") or {}).get("ratio_vs_stl"),
                curve=feat.get("curve_capture_fraction"), corner=feat.get("corner_capture_fraction"),
                sharp_edges=feat.get("n_sharp_edges"), corners=feat.get("n_corners"),
                nonconformal=conf.get("nonconformal"), exit_code=c.get("exit_code"))


def within(r, timeout):
    """A result measured under a longer time limit, as it counts under `timeout`."""
    if r["exit"] != "timeout" and r["seconds"] > timeout:
        r = dict(r, exit="timeout", error=f"no mesh within {timeout:g} s", check=None, own=None)
    return r


def status(r):
    if r["exit"] == 2:
        return "refused"
    if r["exit"] not in (0, 3) or not r.get("check"):
        return "failed"
    return "meshed"


def is_smooth(r):
    c = r.get("check") or {}
    return bool(r.get("smooth")) or (r.get("family") == "folder" and c.get("sharp_edges") == 0)


def misses(r):
    """The bars a meshed part misses."""
    c, out = r["check"], []
    if c["inverted"]:
        out.append("inverted")
    floor = BARS["min_sj_smooth"] if is_smooth(r) else BARS["min_sj"]
    if c["min_sj"] is None or c["min_sj"] < floor:
        out.append("min_sj")
    if c["mean_sj"] is None or c["mean_sj"] < BARS["mean_sj"]:
        out.append("mean_sj")
    if c["hausdorff_rel"] is None or c["hausdorff_rel"] > BARS["hausdorff_rel"]:
        out.append("hausdorff")
    if c["curve"] is not None and c["curve"] < BARS["curve"]:
        out.append("curve")
    if c["corner"] is not None and c["corner"] < BARS["corner"]:
        out.append("corner")
    if c.get("nonconformal"):
        out.append("conformity")
    if r["seconds"] > BARS["seconds"]:
        out.append("time")
    return out


def pct(xs, q):
    xs = sorted(x for x in xs if x is not None)
    if not xs:
        return None
    k = (len(xs) - 1) * q / 100
    lo, hi = int(k), min(int(k) + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def group(results):
    meshed = [r for r in results if status(r) == "meshed"]
    g = dict(parts=len(results), meshed=len(meshed), refused=sum(status(r) == "refused" for r in results),
             failed=sum(status(r) == "failed" for r in results))
    if not meshed:
        return g
    col = lambda k: [r["check"][k] for r in meshed]
    g["min_sj"] = dict(min=pct(col("min_sj"), 0), p5=pct(col("min_sj"), 5), p50=pct(col("min_sj"), 50))
    g["mean_sj"] = dict(min=pct(col("mean_sj"), 0), p5=pct(col("mean_sj"), 5), p50=pct(col("mean_sj"), 50))
    h = col("hausdorff_rel")
    g["hausdorff_pct"] = dict(p50=100 * pct(h, 50), p95=100 * pct(h, 95), max=100 * pct(h, 100))
    cur = [x for x in col("curve") if x is not None]
    g["curve"] = dict(min=pct(cur, 0), p5=pct(cur, 5), p50=pct(cur, 50)) if cur else None
    cor = [x for x in col("corner") if x is not None]
    g["corner"] = dict(min=pct(cor, 0), p5=pct(cor, 5), p50=pct(cor, 50)) if cor else None
    secs = [r["seconds"] for r in meshed]
    g["seconds"] = dict(p50=pct(secs, 50), p95=pct(secs, 95), max=pct(secs, 100))
    m = [misses(r) for r in meshed]
    g["pass"] = {k: sum(k not in x for x in m) for k in
                 ("inverted", "min_sj", "mean_sj", "hausdorff", "curve", "corner", "time")}
    g["pass"]["all_bars"] = sum(not x for x in m)
    g["pass"]["all_but_time"] = sum(not [y for y in x if y != "time"] for x in m)
    g["min_sj_at_least_0_2"] = sum((r["check"]["min_sj"] or 0) >= 0.2 for r in meshed)
    moved = [r for r in meshed if (r.get("moved") or {}).get("own") and r.get("own")]
    if moved:
        g["invariance"] = dict(
            pairs=len(moved),
            same_hexes=sum(r["moved"]["own"]["hexes"] == r["own"]["hexes"] for r in moved),
            min_sj_within_0_005=sum(abs(r["moved"]["own"]["min_sj"] - r["own"]["min_sj"]) <= 0.005 for r in moved))
    return g


def summarise(results):
    halves = sorted({r["half"] for r in results})
    fams = sorted({r["family"] for r in results})
    meshed = [r for r in results if status(r) == "meshed"]
    worst = sorted(meshed, key=lambda r: (-len(misses(r)), r["check"]["min_sj"] or 0))[:10]
    return dict(bars=BARS,
                halves={h: group([r for r in results if h in ("all", r["half"])]) for h in halves + ["all"]
                        if h != "all" or len(halves) > 1},
                families={f: group([r for r in results if r["family"] == f]) for f in fams},
                worst=[dict(name=r["name"], family=r["family"], half=r["half"], misses=misses(r),
                            **{k: r["check"][k] for k in ("hexes", "min_sj", "mean_sj", "inverted",
                                                         "hausdorff_rel", "curve", "corner")},
                            seconds=r["seconds"]) for r in worst if misses(r)],
                unmeshed=[dict(name=r["name"], exit=r["exit"], error=r.get("error") or r.get("check_error"))
                          for r in results if status(r) != "meshed"])


def f3(x, scale=1.0, fmt="{:.3f}"):
    return "-" if x is None else fmt.format(x * scale)


def render(s, markdown=False):
    text = render_text(s)
    if not markdown:
        return text
    out, rows = [], text.splitlines()
    head = [c.strip() for c in rows[0].split(" | ")]
    out.append("| " + " | ".join(head) + " |")
    out.append("|" + "---|" * len(head))
    rest = 1
    for r in rows[1:]:
        if " | " not in r:
            break
        cells = [c.strip() for c in r.split(" | ")]
        out.append("| " + " | ".join(cells + [""] * (len(head) - len(cells))) + " |")
        rest += 1
    out.append("")
    out += [("- " + r.strip()) if r.startswith("  ") else r for r in rows[rest:]]
    return "\n".join(out)


def render_text(s):
    lines = []
    head = ("group", "parts", "meshed", "refused", "failed", "minSJ min/p5/p50", "meanSJ min/p5/p50",
            "H% p50/p95/max", "curve min/p5", "corner min", "s p50/max", "meshed parts meeting each bar: inv minSJ mean H curve corner time, and ALL")
    lines.append(" | ".join(head))

    def row(name, g):
        if not g.get("meshed"):
            return f"{name} | {g['parts']} | 0 | {g['refused']} | {g['failed']} |"
        ms, mn, h, c, k, t, p = g["min_sj"], g["mean_sj"], g["hausdorff_pct"], g["curve"], g["corner"], \
            g["seconds"], g["pass"]
        n = g["meshed"]
        return " | ".join([
            name, str(g["parts"]), str(n), str(g["refused"]), str(g["failed"]),
            f"{f3(ms['min'])}/{f3(ms['p5'])}/{f3(ms['p50'])}", f"{f3(mn['min'])}/{f3(mn['p5'])}/{f3(mn['p50'])}",
            f"{h['p50']:.3f}/{h['p95']:.3f}/{h['max']:.2f}",
            f"{f3(c and c['min'])}/{f3(c and c['p5'])}" if c else "-", f3(k and k["min"]) if k else "-",
            f"{t['p50']:.1f}/{t['max']:.1f}",
            " ".join(f"{p[x]}" for x in ("inverted", "min_sj", "mean_sj", "hausdorff", "curve", "corner", "time"))
            + f" {p['all_bars']}/{n} (of {g['parts']})"])
    for h, g in s["halves"].items():
        lines.append(row(f"half {h}", g))
    for f, g in s["families"].items():
        lines.append(row(f"  {f}", g))
    for h, g in s["halves"].items():
        if g.get("invariance"):
            i = g["invariance"]
            lines.append(f"invariance ({h}): {i['same_hexes']}/{i['pairs']} same hex count moved and shuffled, "
                         f"{i['min_sj_within_0_005']}/{i['pairs']} min SJ within 0.005")
    if s["worst"]:
        lines.append("worst parts:")
        for w in s["worst"]:
            lines.append(f"  {w['name']} ({w['half']}): misses {','.join(w['misses'])}; hexes {w['hexes']} "
                         f"min {f3(w['min_sj'])} mean {f3(w['mean_sj'])} inverted {w['inverted']} "
                         f"H {f3(w['hausdorff_rel'], 100)} % curve {f3(w['curve'])} corner {f3(w['corner'])} "
                         f"{w['seconds']:.1f} s")
    for u in s["unmeshed"]:
        lines.append(f"  not meshed: {u['name']} (exit {u['exit']}): {u['error']}")
    return "\n".join(lines)


def load(path, timeout=None):
    """A run's summary.json, or its results folder (every PART.result.json in it, summarised,
    those over `timeout` seconds counted as not meshed in time)."""
    import os
    if os.path.isdir(path):
        names = sorted(f for f in os.listdir(path) if f.endswith(".result.json"))
        rs = [json.load(open(os.path.join(path, f))) for f in names]
        return summarise([within(r, timeout) if timeout else r for r in rs])
    return json.load(open(path))


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("path", help="summary.json or a results folder")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--timeout", type=float, help="with a folder: seconds over which a part counts as not meshed")
    a = ap.parse_args()
    print(render(load(a.path, a.timeout), markdown=a.markdown))
