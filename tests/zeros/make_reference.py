#!/usr/bin/env python3
"""High-precision reference zeros for tests/zeros_reference.rs (issue 10).

For each case, `flexdyn analyze --json` prints the very matrices the analysis uses
(M, K, D, the state-space B = [0; M^-1 b] and C = [c_q, c_v]); this script recomputes, in
50-digit arithmetic (mpmath), the transmission zeros of every position-output pair from
those matrices, by a method independent of the Rust code: b from M (M^-1 b) (see
input_column: the unit vector of a joint torque where that is within rounding); orthonormal null
bases T of c^T and W of b^T by Householder in mpmath; zeros = eigenvalues of
(W^T M T) s^2 + (W^T D T) s + W^T K T, by the companion matrix with (W^T M T)^-1 formed in
50 digits (its condition number, up to ~1e15 here, costs 15 of the 50 digits), mp.eig.
For larger problems (companion above 40x40) mp.eig is too slow: there the companion, formed
in 50 digits, is rounded to double and numpy's eig gives starting values only (from the
reversed companion, mu = 1/s, accurate for the lowest zeros); each of the 10
lowest is then converged in 40-digit arithmetic by two-sided Rayleigh quotient iteration on
Q(s) itself (inverse iteration with LU solves in mpmath, then the root of y^H Q(s) x = 0
nearest s), until the step is below 1e-30 relative. The count is that of the companion
(2(n-1) finite eigenvalues: W^T M T is invertible when c M^-1 b != 0).
It stores the 10 lowest zeros (ascending |z|) and the total count per pair.

Run from the repository root after `cargo build`:  python3 tests/zeros/make_reference.py
(all cases), or with case names (`... make_reference.py ritz20 elements40`) to recompute
only those and keep the other cases of reference.json as they are.
"""
import json
import subprocess
import sys

import mpmath as mp
import numpy as np

mp.mp.dps = 50
FLEXDYN = "target/debug/flexdyn"
CASES = [
    ("elements8", "examples/seed_elements.flex", "elements:8"),
    ("modes3", "examples/seed_modes.flex", None),
    ("modes8", "examples/seed_modes.flex", "modes:8"),
    ("ritz5", "tests/zeros/seed_ritz5_moment_free.flex", None),
    ("ritz_shapes6", "tests/zeros/seed_ritz_shapes6.flex", None),
    ("uniform10", "tests/zeros/seed_uniform10.flex", None),
    ("other_elements12", "tests/zeros/other_elements.flex", None),
    ("elements16", "examples/seed_elements.flex", "elements:16"),
    # The largest sizes: Ritz degree 20, 40 cubic elements (seed arm).
    ("ritz20", "examples/seed_ritz.flex", "ritz:20"),
    ("elements40", "examples/seed_elements.flex", "elements:40"),
    # Not yet generated (see the report of issue 10):
    # ("elements24", "examples/seed_elements.flex", "elements:24"),
    # ("uniform40", "tests/zeros/seed_uniform40.flex", None),
]
LOWEST = 10


def householder_null(v):
    """Columns 2..n of the Householder reflector mapping v to a multiple of e1."""
    n = len(v)
    nv = mp.sqrt(sum(x * x for x in v))
    u = [x / nv for x in v]
    u[0] += 1 if u[0] >= 0 else -1
    uu = sum(x * x for x in u)
    t = mp.matrix(n, n - 1)
    for j in range(1, n):
        for i in range(n):
            t[i, j - 1] = (1 if i == j else 0) - 2 * u[i] * u[j] / uu
    return t


def input_column(M, Bl):
    """The input column b itself, as near as the JSON tells it. The JSON gives only
    B = [0; M^-1 b], rounded from a double solve, and M (M^-1 b) differs from b by that
    solve's residual, ~ n eps ||M|| ||M^-1 b||: up to 4e-11 for the Ritz monomial basis
    (kappa(M) = 6e10), which moved its tip zeros by up to 9e-7 and its c M^-1 b by 2e-5
    relative. A torque on a joint angle coordinate (lumped chains, elements, Ritz) has a
    unit column: when the integer vector nearest M (M^-1 b) is within that residual, it is
    b. Otherwise (assumed modes: the shapes' slopes at the root enter b) M (M^-1 b) is
    used, exact to the residual."""
    n = M.rows
    rec = M * Bl
    b = mp.matrix([[mp.nint(x)] for x in rec])
    resid = max(abs(rec[i] - b[i]) for i in range(n))
    scale = mp.norm(M) * mp.norm(Bl)
    if resid <= 1e3 * n * mp.mpf(2) ** -52 * scale and max(abs(x) for x in b) > 0:
        return b
    return rec


def zeros_of(M, D, K, b, c):
    n = M.rows
    minv_b = mp.lu_solve(M, b)
    gain = sum(c[i] * minv_b[i] for i in range(n))
    scale = mp.sqrt(sum(x * x for x in c)) * mp.sqrt(sum(x * x for x in minv_b))
    if abs(gain) <= mp.mpf("1e-30") * scale:
        return None
    T = householder_null(c)
    W = householder_null(b)
    mh, dh, kh = W.T * M * T, W.T * D * T, W.T * K * T
    m = n - 1
    comp = mp.matrix(2 * m, 2 * m)
    mhi = mp.inverse(mh)
    xk, xd = mhi * kh, mhi * dh
    for i in range(m):
        comp[i, m + i] = 1
        for j in range(m):
            comp[m + i, j] = -xk[i, j]
            comp[m + i, m + j] = -xd[i, j]
    if 2 * m <= 64:
        with mp.workdps(50 if 2 * m <= 40 else 30):
            ev = mp.eig(comp, left=False, right=False)
        return sorted(ev, key=lambda z: (abs(z), mp.im(z)))
    # Starting values from the reversed companion (mu = 1/s, (W^T K T)^-1 formed in 50
    # digits): in double its eigenvalues are accurate relative to its norm, so the largest
    # mu, i.e. the lowest zeros, are good starts even when W^T M T is nearly singular (there
    # the forward companion's norm, ~1e17, swamps them). Needs W^T K T invertible, i.e. no
    # zero at s = 0 (true where this path is used: every output sees the rigid mode).
    khi = mp.inverse(kh)
    rev = mp.matrix(2 * m, 2 * m)
    ym, yd = khi * mh, khi * dh
    for i in range(m):
        rev[i, m + i] = 1
        for j in range(m):
            rev[m + i, j] = -ym[i, j]
            rev[m + i, m + j] = -yd[i, j]
    mu = np.linalg.eigvals(np.array([[float(rev[i, j]) for j in range(2 * m)]
                                     for i in range(2 * m)]))
    start = sorted((1 / x for x in mu if x != 0), key=lambda z: (abs(z), z.imag))
    low = []
    for z0 in start[:LOWEST]:
        if z0.imag < 0 and any(abs(complex(w) - z0.conjugate()) < 1e-6 * abs(z0) for w in low):
            continue
        z = rqi(mh, dh, kh, mp.mpc(z0.real, z0.imag))
        # Two starts converging to one zero would hide another: refuse.
        if any(abs(z - w) < mp.mpf("1e-20") * abs(z) for w in low):
            raise RuntimeError(f"two starting values converged to {z}")
        low.append(z)
    out = []
    for z in low:
        out.append(z)
        if abs(mp.im(z)) > 1e-25 * abs(z):
            out.append(mp.conj(z))
        else:
            out[-1] = mp.mpc(mp.re(z), 0)
    out = sorted(out, key=lambda z: (abs(z), mp.im(z)))
    return out + [None] * (2 * m - len(out))


def rqi(mh, dh, kh, s):
    m = mh.rows
    with mp.workdps(40):
        x = mp.matrix([[1 + mp.mpf(i) / 7] for i in range(m)])
        y = mp.matrix([[1 - mp.mpf(i) / 11] for i in range(m)])
        for _ in range(30):
            q = mh * s * s + dh * s + kh
            try:
                x = mp.lu_solve(q, x)
                y = mp.lu_solve(q.H, y)
            except ZeroDivisionError:
                # Q(s) singular at 40 digits: s is a zero to working precision.
                break
            x = x / mp.norm(x)
            y = y / mp.norm(y)
            a = (y.H * mh * x)[0]
            b = (y.H * dh * x)[0]
            c = (y.H * kh * x)[0]
            disc = mp.sqrt(b * b - 4 * a * c)
            r1, r2 = (-b + disc) / (2 * a), (-b - disc) / (2 * a)
            new = r1 if abs(r1 - s) < abs(r2 - s) else r2
            step = abs(new - s)
            s = new
            if step < mp.mpf("1e-30") * abs(s):
                break
        else:
            raise RuntimeError(f"no convergence at {s}")
    return s


def main():
    only = sys.argv[1:]
    unknown = [n for n in only if n not in {c[0] for c in CASES}]
    if unknown:
        sys.exit(f"unknown case(s): {unknown}")
    out = {}
    if only:
        with open("tests/zeros/reference.json") as f:
            out = json.load(f)
    for name, path, method in CASES:
        if only and name not in only:
            continue
        cmd = [FLEXDYN, "analyze", "--json", path] + (["--method", method] if method else [])
        rep = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
        n = rep["dof"]
        M = mp.matrix([[mp.mpf(x) for x in r] for r in rep["mass"]])
        K = mp.matrix([[mp.mpf(x) for x in r] for r in rep["stiffness"]])
        D = mp.matrix([[mp.mpf(x) for x in r] for r in rep["damping"]])
        ss = rep["state_space"]
        Bl = mp.matrix([[mp.mpf(ss["B"][n + i][0])] for i in range(n)])
        b = input_column(M, Bl)
        pairs = []
        for oi, oname in enumerate(ss["outputs"]):
            row = ss["C"][oi]
            cq, cv = row[:n], row[n:]
            if any(x != 0 for x in cv):
                continue
            c = mp.matrix([[mp.mpf(x)] for x in cq])
            ev = zeros_of(M, D, K, b, c)
            if ev is None:
                print(f"{name} {oname}: c M^-1 b = 0, skipped", file=sys.stderr)
                continue
            low = [[mp.nstr(mp.re(z), 25), mp.nstr(mp.im(z), 25)] for z in ev[:LOWEST]
                   if z is not None]
            pairs.append({"input": ss["inputs"][0], "output": oname, "count": len(ev),
                          "lowest": low})
            print(f"{name} {oname}: {len(ev)} zeros, lowest {mp.nstr(ev[0], 12)}",
                  file=sys.stderr)
        out[name] = {"file": path, "method": method, "dof": n, "pairs": pairs}
        with open("tests/zeros/reference.json", "w") as f:
            json.dump(out, f, indent=1)
            f.write("\n")


if __name__ == "__main__":
    main()
