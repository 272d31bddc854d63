"""Deviation of flexdyn swings from the Exudyn reference (tests/reference/two_link_swing_exudyn.csv).

Usage: python3 tests/reference/compare_two_link_swing.py [--ref REF.csv] RUN.csv [RUN.csv ...]
(REF.csv defaults to two_link_swing_exudyn.csv; two_link_swing_exudyn_lumped4.csv is the
reference of tests/models/two_link_swing_lumped4.flex), where each RUN.csv is `flexdyn simulate MODEL --csv RUN.csv` of the two-link swing (columns
t, q1, q2, ...; 0.01 s samples or finer: the reference's sample times are picked out).
Prints max |dq1|, max |dq2| over the reference's 121 samples and where they occur.
"""
import csv
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def read(path):
    rows = {}
    with open(path) as f:
        lines = [line for line in f if not line.startswith("#")]
    for r in csv.DictReader(lines):
        k = round(float(r["t"]) * 100)
        if abs(float(r["t"]) * 100 - k) < 1e-6:
            rows[k] = (float(r["q1"]), float(r["q2"]))
    return rows


def main():
    args = sys.argv[1:]
    ref_path = os.path.join(HERE, "two_link_swing_exudyn.csv")
    if args[:1] == ["--ref"]:
        ref_path, args = args[1], args[2:]
    ref = read(ref_path)
    for path in args:
        run = read(path)
        missing = [k for k in ref if k not in run]
        if missing:
            sys.exit(f"{path}: no sample at t = {missing[0] / 100} s")
        d1 = max((abs(run[k][0] - ref[k][0]), k) for k in ref)
        d2 = max((abs(run[k][1] - ref[k][1]), k) for k in ref)
        print(f"{path}: max |dq1| {d1[0]:.2e} rad (t = {d1[1] / 100:.2f} s), "
              f"max |dq2| {d2[0]:.2e} rad (t = {d2[1] / 100:.2f} s)")


if __name__ == "__main__":
    main()
