"""Where a corpus run's time goes: for each half, the seconds of every stage and of the smoothing
stage's steps, summed over the parts, and the slowest parts with their split.

    python3 scripts/corpus/seconds.py RESULTS [--half tune|test|all] [--worst N]

RESULTS is a folder that scripts/corpus/run.py wrote (PART.result.json with PART.report.json
beside it). The smoothing steps are those of `smoothing.seconds` in the report
(src/hex/smooth/resmooth.rs, `smooth_by_places`): the first smoothing, the rounds again at the inverted
and the 0.3 bars, putting nodes back on their roles, the rounds at the poor bar, regularising and
moving the nodes still off their roles towards them. Parts over the time limit wrote no report:
they are counted apart, at the limit they were stopped at. Run with one thread a job, the
seconds are one core's.
"""
import argparse
import glob
import json
import os


def load(results, half):
    parts, stopped = [], []
    for res in sorted(glob.glob(os.path.join(results, "*.result.json"))):
        r = json.load(open(res))
        if half != "all" and (r.get("half") or "all") != half:
            continue
        rep = res[: -len(".result.json")] + ".report.json"
        if not os.path.exists(rep):
            stopped.append((r["name"], r.get("seconds") or 0.0))
            continue
        try:
            report = json.load(open(rep))
        except ValueError:
            stopped.append((r["name"], r.get("seconds") or 0.0))
            continue
        stages = {s["stage"]: s["seconds"] for s in report["stages"]}
        steps = report.get("smoothing", {}).get("seconds") or {}
        parts.append((r["name"], report["total_seconds"], stages, steps))
    return parts, stopped


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("--half", choices=["tune", "test", "all"], default="all")
    ap.add_argument("--worst", type=int, default=10)
    a = ap.parse_args()
    halves = ["tune", "test"] if a.half == "all" else [a.half]
    for half in halves:
        parts, stopped = load(a.results, half)
        if not parts and not stopped:
            continue
        total = sum(t for _, t, _, _ in parts)
        print(f"{half}: {len(parts)} parts with a report, {total:.0f} s; {len(stopped)} stopped at the limit "
              f"({sum(s for _, s in stopped):.0f} s)")
        sums = {}
        for _, _, stages, steps in parts:
            for k, v in stages.items():
                sums[k] = sums.get(k, 0.0) + v
            for k, v in steps.items():
                sums["smooth: " + k] = sums.get("smooth: " + k, 0.0) + v
        for k, v in sorted(sums.items(), key=lambda kv: -kv[1]):
            if v >= 0.05 * max(total, 1e-9) / 10:
                print(f"  {k:24} {v:8.1f} s  {100 * v / max(total, 1e-9):5.1f} %")
        print(f"  slowest {a.worst}:")
        for name, t, stages, steps in sorted(parts, key=lambda p: -p[1])[: a.worst]:
            split = ", ".join(f"{k} {v:.1f}" for k, v in steps.items() if v >= 0.05)
            others = ", ".join(f"{k} {v:.1f}" for k, v in stages.items() if k != "smooth" and v >= 0.1 * t)
            print(f"    {name:16} {t:6.1f} s  smooth {stages.get('smooth', 0):.1f} ({split})"
                  + (f"; {others}" if others else ""))


if __name__ == "__main__":
    main()
