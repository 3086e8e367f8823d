"""Sum the rounds of smoothing again over a corpus run: for each half, bar and round, how many
parts ran it, how many places it smoothed and took, and its seconds.

    python3 scripts/corpus/rounds.py RESULTS [--half tune|test|all]

RESULTS is a folder that scripts/corpus/run.py wrote (PART.result.json with PART.report.json
beside it); each report's `smoothing.rounds` lists the rounds (src/hex/smooth/resmooth.rs, `Round`).
Parts over the time limit wrote no report and are not counted. A round that takes no place
leaves the mesh as it was: rounds that never take one anywhere cost time for nothing.
"""
import argparse
import glob
import json
import os


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("results")
    ap.add_argument("--half", choices=["tune", "test", "all"], default="all")
    a = ap.parse_args()
    rows = {}
    parts = 0
    for res in sorted(glob.glob(os.path.join(a.results, "*.result.json"))):
        r = json.load(open(res))
        half = r.get("half") or "all"
        if a.half != "all" and half != a.half:
            continue
        rep = res[: -len(".result.json")] + ".report.json"
        if not os.path.exists(rep):
            continue
        try:
            rounds = json.load(open(rep)).get("smoothing", {}).get("rounds") or []
        except ValueError:
            continue
        parts += 1
        for x in rounds:
            k = (half, x["bar"], x["round"])
            t = rows.setdefault(k, [0, 0, 0, 0, 0.0])
            t[0] += 1
            t[1] += x["places"]
            t[2] += x["taken"]
            t[3] += x["nodes"]
            t[4] += x["seconds"]
    print(f"{parts} parts with a report")
    print("half | bar | round | parts | places | taken | nodes | seconds")
    for (half, bar, rnd), (n, places, taken, nodes, secs) in sorted(rows.items()):
        print(f"{half} | {bar:g} | {rnd} | {n} | {places} | {taken} | {nodes} | {secs:.1f}")


if __name__ == "__main__":
    main()
