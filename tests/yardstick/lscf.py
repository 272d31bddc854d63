"""Yardstick for `flexdyn fit` (issue 14), outside the test suite: sdypy-EMA's LSCF on the
same synthetic frequency responses as runtime/src/fit/tests.rs
(`noisy_modal_sums_give_every_ratio_within_two_percent`, here over 20 seeds).

The data are regenerated bit for bit: the same modal sums (rigid mode + 3 flexible modes,
two parameter sets), the same xorshift64* / Box-Muller noise (2 % per part, relative), the
same 1500 points from 0.5 w1 to 2 w3 — but *linearly* spaced, as LSCF's z-domain basis
needs (on the test's log-spaced grid it picks spurious poles: worst errors of 100 % and
more were seen). LSCF is set up as a user would: the accelerance -w^2 H, frequencies in Hz,
the band from 0.5 w1 to the end of the data, poles picked from the stabilisation chart's
stable poles closest to the known frequencies. flexdyn's figures on the same linear grid come
from the ignored test `yardstick_on_the_lscf_grid` (runtime/src/fit/tests.rs), stored in
flexdyn_results.txt.

    pip install sdypy-EMA
    python3 tests/yardstick/lscf.py [SEEDS] > tests/yardstick/lscf_results.json 2> /dev/null
"""
import json
import math
import sys
import warnings

import numpy as np
from sdypy import EMA

MASK = (1 << 64) - 1
SCALE = 10.0

CASES = [
    dict(
        phi=[[0.5, 0.4, 0.3, 0.2], [0.5, 0.9, -0.4, -0.5], [0.5, 0.2, 0.8, 0.4], [0.5, -0.6, 0.1, 1.0]],
        omega=[12.0, 47.0, 130.0], zeta=[0.012, 0.025, 0.04],
        b=[1.0, 0.0, 0.0, 0.0], c=[0.2, 0.0, 0.3, 1.0]),
    dict(
        phi=[[0.3, 0.7, -0.2, 0.1], [0.3, 0.1, 0.6, -0.3], [0.3, -0.5, 0.3, 0.7], [0.3, 0.2, -0.6, 0.4]],
        omega=[5.0, 9.0, 31.0], zeta=[0.05, 0.008, 0.02],
        b=[1.0, 0.5, 0.0, 0.0], c=[0.0, 0.3, 0.2, 1.0]),
]


class Rng:
    """runtime/src/fit/tests.rs `Rng`: xorshift64*, Box-Muller."""

    def __init__(self, seed):
        self.s = seed & MASK

    def uniform(self):
        x = self.s
        x ^= x >> 12
        x ^= (x << 25) & MASK
        x ^= x >> 27
        self.s = x
        v = (x * 0x2545F4914F6CDD1D) & MASK
        return ((v >> 11) + 0.5) / float(1 << 53)

    def normal(self):
        a, b = self.uniform(), self.uniform()
        return math.sqrt(-2.0 * math.log(a)) * math.cos(2.0 * math.pi * b)


def data(case, points, noise, seed):
    phi = np.array(case["phi"])
    b, c = np.array(case["b"]), np.array(case["c"])
    r = [float(c @ phi[:, k]) * float(phi[:, k] @ b) for k in range(4)]
    lo, hi = 0.5 * case["omega"][0], 2.0 * case["omega"][2]
    rng = Rng(0x9E3779B97F4A7C15 ^ ((seed * 0x10000001) & MASK))
    w = np.array([lo + (hi - lo) * i / (points - 1) for i in range(points)])
    h = []
    for x in w:
        v = r[0] / complex(-x * x, 0.0)
        for k in range(3):
            wk, zk = case["omega"][k], case["zeta"][k]
            v += r[k + 1] / complex(wk * wk - x * x, 2.0 * zk * wk * x)
        re = 1.0 + noise * rng.normal()
        im = noise * rng.normal()
        h.append(v * complex(re, im))
    return w, np.array(h)


def lscf(w, h, omega):
    acc = -(w ** 2) * h
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # Frequencies scaled by SCALE: sdypy's pole picker searches integer windows
        # (f_window // i), too coarse for modes of 1-2 Hz; damping ratios are unaffected.
        f = w * SCALE
        m = EMA.Model(frf=acc[None, :], freq=f, lower=f[0], upper=f[-1],
                      pol_order_high=60, frf_form="accelerance")
        m.get_poles(show_progress=False)
        fn = [x * SCALE for x in omega]
        m.select_closest_poles(fn, f_window=0.3 * fn[0])
    return [float(x) for x in m.nat_xi], [float(x) / SCALE for x in m.nat_freq]


def main():
    seeds = range(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
    out = {"method": "sdypy-EMA LSCF (accelerance, band 0.5 w1 .. end, pol_order_high 60, "
                     "closest stable poles)", "noise": 0.02, "points": 1500,
           "grid": "linear", "sets": []}
    for s, case in enumerate(CASES):
        rows, worst = [], 0.0
        for seed in seeds:
            w, h = data(case, 1500, 0.02, seed)
            xi, fn = lscf(w, h, case["omega"])
            err = [abs(a - z) / z for a, z in zip(xi, case["zeta"])]
            worst = max(worst, max(err))
            rows.append({"seed": seed, "damping_ratios": xi, "frequencies": fn,
                         "relative_errors": err})
        out["sets"].append({"set": s, "zeta": case["zeta"], "omega": case["omega"],
                            "worst_relative_error": worst, "runs": rows})
        print(f"set {s}: LSCF worst relative error {worst:.4f}", file=sys.stderr)
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
