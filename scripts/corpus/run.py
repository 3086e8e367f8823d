#!/usr/bin/env python3
"""Mesh every STL of a folder with hexsculpt, check each mesh with an independent checker, and
print the corpus table (scripts/corpus/table.py).

    python run.py DIR [--out OUT] [--jobs J] [--half tune|test|all] [--cells N] [--timeout S]
                      [--invariance] [--mesh-args "--boundary both"] [--checker PATH --check-python PY]
                      [--binary PATH]

DIR is a generated corpus (with manifest.json: families, halves, smooth parts) or any folder of
STL files (each then counts as family "folder", half "all"). Each part is meshed at the default
size (or --cells) with one thread per job, written to OUT/PART.vtu, checked, and the mesh
deleted unless --keep. Results go to OUT/PART.result.json (read again on a later run with the
same options unless --fresh, so an interrupted run goes on where it stopped) and the table
to OUT/summary.json. With --invariance each part is meshed again after a random rigid motion
with its triangles shuffled and their corners rotated, and the two runs' hex counts and minima
are compared (hexsculpt's own report).
"""
import argparse
import json
import os
import random
import struct
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import table  # noqa: E402


def parts_of(folder, half):
    man = os.path.join(folder, "manifest.json")
    if os.path.exists(man):
        parts = json.load(open(man))["parts"]
    else:
        parts = [dict(name=f[:-4], family="folder", half="all", level="as given", smooth=False)
                 for f in sorted(os.listdir(folder)) if f.lower().endswith(".stl")]
    for p in parts:
        p["stl"] = os.path.join(folder, p["name"] + ".stl")
        if not os.path.exists(p["stl"]):
            alt = [f for f in os.listdir(folder) if f.lower() == p["name"].lower() + ".stl"]
            p["stl"] = os.path.join(folder, alt[0]) if alt else p["stl"]
    return [p for p in parts if half == "all" or p["half"] == half]


def moved_copy(src, dst, seed):
    """The same triangles after a random rotation and translation, shuffled, corners rotated."""
    import math
    data = open(src, "rb").read()
    n = struct.unpack_from("<I", data, 80)[0]
    if 84 + 50 * n != len(data):
        raise ValueError("ASCII STL: the invariance copy needs a binary one")
    rng = random.Random(seed)
    q = [rng.gauss(0, 1) for _ in range(4)]
    s = math.sqrt(sum(x * x for x in q))
    w, x, y, z = (c / s for c in q)
    R = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    t = [rng.uniform(-1, 1) for _ in range(3)]
    tris = []
    for k in range(n):
        v = struct.unpack_from("<12f", data, 84 + 50 * k)[3:]
        pts = [v[0:3], v[3:6], v[6:9]]
        r = rng.randrange(3)
        pts = pts[r:] + pts[:r]
        tris.append([[sum(R[i][j] * p[j] for j in range(3)) + t[i] for i in range(3)] for p in pts])
    rng.shuffle(tris)
    out = bytearray(b"moved copy".ljust(80, b" ") + struct.pack("<I", n))
    for tri in tris:
        out += struct.pack("<12fH", 0, 0, 0, *tri[0], *tri[1], *tri[2], 0)
    open(dst, "wb").write(bytes(out))


def mesh(a, stl, vtu, report):
    cmd = [a.binary, "mesh", stl, "-o", vtu, "--report", report, "--threads", "1", "--quiet"]
    if a.cells:
        cmd += ["--cells", str(a.cells)]
    cmd += a.mesh_args.split()
    t0 = time.monotonic()
    try:
        pr = subprocess.run(cmd, capture_output=True, text=True, timeout=a.timeout)
        rc, err = pr.returncode, pr.stderr.strip().splitlines()
    except subprocess.TimeoutExpired:
        rc, err = "timeout", [f"no mesh within {a.timeout} s"]
    secs = time.monotonic() - t0
    own = None
    if os.path.exists(report):
        try:
            own = json.load(open(report))
        except ValueError:
            own = None
    errline = next((l for l in err if l.startswith("error")), err[-1] if err else "")
    return dict(exit=rc, seconds=round(secs, 3), error=errline if rc not in (0, 3) else None, own=own)


def own_numbers(own):
    if not own:
        return None
    q = own.get("quality") or {}
    return dict(hexes=q.get("hexes"), min_sj=q.get("min_scaled_jacobian"), mean_sj=q.get("mean_scaled_jacobian"))


def one(a, p):
    res_path = os.path.join(a.out, p["name"] + ".result.json")
    if os.path.exists(res_path) and not a.fresh:
        return table.within(json.load(open(res_path)), a.timeout)
    vtu = os.path.join(a.out, p["name"] + ".vtu")
    rep = os.path.join(a.out, p["name"] + ".report.json")
    r = dict({k: p.get(k) for k in ("name", "family", "half", "level", "smooth")}, stl=p["stl"])
    r.update(mesh(a, p["stl"], vtu, rep))
    r["own"] = own_numbers(r["own"])
    if r["exit"] in (0, 3) and os.path.exists(vtu):
        cj = os.path.join(a.out, p["name"] + ".check.json")
        try:
            subprocess.run([a.check_python, a.checker, vtu, "--stl", p["stl"], "--json", cj, "--quiet"],
                           capture_output=True, timeout=max(600, a.timeout))
            r["check"] = table.check_numbers(json.load(open(cj)))
        except (subprocess.TimeoutExpired, OSError, ValueError) as e:
            r["check"] = None
            r["check_error"] = str(e)
        if not a.keep:
            os.remove(vtu)
    if a.invariance and r["exit"] in (0, 3):
        moved = os.path.join(a.out, p["name"] + ".moved.stl")
        try:
            moved_copy(p["stl"], moved, hash(p["name"]) & 0xFFFF)
            m = mesh(a, moved, vtu + ".moved.vtu", rep + ".moved.json")
            r["moved"] = dict(exit=m["exit"], seconds=m["seconds"], own=own_numbers(m["own"]))
        except ValueError as e:
            r["moved"] = dict(exit="skipped", error=str(e))
        for f in (moved, vtu + ".moved.vtu"):
            if os.path.exists(f):
                os.remove(f)
    json.dump(r, open(res_path + ".tmp", "w"), indent=1)
    os.replace(res_path + ".tmp", res_path)
    return r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--out", default=None, help="results folder (default: DIR/../<dir name>-results)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    ap.add_argument("--half", choices=["tune", "test", "all"], default="all")
    ap.add_argument("--cells", type=int, help="hexes to aim for (default: hexsculpt's default size)")
    ap.add_argument("--timeout", type=float, default=300, help="seconds per run before it counts as failed")
    ap.add_argument("--only", help="comma-separated part names")
    ap.add_argument("--invariance", action="store_true", help="also mesh a moved, shuffled copy of each part")
    ap.add_argument("--mesh-args", default="", help="more options for hexsculpt mesh, e.g. '--boundary both'")
    ap.add_argument("--keep", action="store_true", help="keep the meshes")
    ap.add_argument("--fresh", action="store_true", help="mesh again parts that have a result already")
    ap.add_argument("--binary", default=os.path.join(HERE, "..", "..", "target", "release", "hexsculpt"))
    ap.add_argument("--checker", default=os.path.join(HERE, "..", "..", "..", "shared", "tools", "check_mesh.py"))
    ap.add_argument("--check-python", default=os.environ.get("CHECK_PYTHON", "/tmp/check-venv/bin/python"))
    ap.add_argument("--json", help="write the table here too (default OUT/summary.json)")
    a = ap.parse_args(argv)
    a.out = a.out or os.path.join(os.path.dirname(os.path.abspath(a.dir)),
                                  os.path.basename(os.path.abspath(a.dir)) + "-results")
    os.makedirs(a.out, exist_ok=True)
    parts = parts_of(a.dir, a.half)
    if a.only:
        want = set(a.only.split(","))
        parts = [p for p in parts if p["name"] in want]
    done = [0]

    def go(p):
        r = one(a, p)
        done[0] += 1
        c = r.get("check") or {}
        print(f"[{done[0]}/{len(parts)}] {p['name']}: exit {r['exit']} {r['seconds']:.1f} s"
              + (f" min {c.get('min_sj'):.3f} mean {c.get('mean_sj'):.3f} H {100 * c.get('hausdorff_rel'):.3f} %"
                 if c.get("min_sj") is not None else f" {r.get('error') or ''}"), file=sys.stderr, flush=True)
        return r

    with ThreadPoolExecutor(max_workers=a.jobs) as ex:
        results = list(ex.map(go, parts))
    summary = table.summarise(results)
    print(table.render(summary))
    path = a.json or os.path.join(a.out, "summary.json")
    json.dump(dict(summary, parts=results), open(path + ".tmp", "w"), indent=1)
    os.replace(path + ".tmp", path)
    print(f"table and per-part numbers: {path}")


if __name__ == "__main__":
    main()
