"""A third model of issue 15's two-link swing, to tell which of flexdyn and Exudyn is off.

flexdyn's elements(8) run of tests/models/two_link_swing_elements.flex differs from the Exudyn
reference (two_link_swing_exudyn.csv) by 2.2e-3 / 5.0e-3 rad in q1 / q2. This script is an
independent floating-frame model of the same arm, written from the textbook kinematics (numpy
only, nothing of flexdyn or Exudyn), in two variants:
- without foreshortening (flexdyn's stated model: each link's points at
  r + R(theta) [x; w(x)], w from the root tangent, small deflections, full kinetic energy, so
  the frame's centrifugal softening is in but no geometric stiffening);
- with foreshortening: the points at r + R(theta) [x + u(x); w(x)], u = -1/2 int_0^x w'^2 (an
  inextensible link to second order; its kinetic energy gives the geometric stiffening of the
  axial loads).

Results (--shapes 5, RK4 at 1e-4 s; max |dq1|, max |dq2| over the 121 samples):
    without foreshortening vs flexdyn elements(8)   4.3e-06  3.9e-04
    without foreshortening vs Exudyn ANCF           2.2e-03  5.1e-03
    with foreshortening    vs Exudyn ANCF           6.5e-05  3.7e-04
    with foreshortening    vs flexdyn elements(8)   2.2e-03  4.9e-03
    6 shapes: without vs flexdyn 9.6e-07 / 3.9e-04, with vs ANCF 6.4e-05 / 6.7e-04;
    q1 moves 1.2e-05 from 4 to 5 shapes and 4e-06 from 5 to 6.
(These figures are of flexdyn before it added foreshortening to its chains; with the term,
flexdyn's elements(8) is 5.1e-5 / 2.7e-4 rad from Exudyn, tests/chain.rs.)
So the gap was the omitted foreshortening alone: flexdyn computed its stated model correctly,
and Exudyn's geometrically exact cables agree with the consistent second-order model. (q2's
few 1e-4 are this model's truncation and RK4's handling of its top modes: the largest sit at
t = 0.61-0.63 s, just after the torque step, where the upper link's high modes ring in q2,
measured from its tip tangent. The 6e-5 left in q1 with foreshortening is of the order of the
terms both floating-frame variants drop: w'^2 ~ 3e-3 times the ~0.03 rad flexible part.)

The model: q = (theta1, eta1, theta2, eta2); each link's deflection w = sum eta_k (x/l)^(k+1),
k = 1..P (Ritz polynomials clamped at the root: w(0) = w'(0) = 0), elastic energy
1/2 EI int w''^2 (exact integrals). Link 2's root at link 1's tip, its root tangent theta2;
q1 = theta1, q2 = theta2 - (theta1 + w1'(l1)). Masses: each link by 16-point Gauss quadrature,
the elbow's 1.2 kg at link 1's tip, the payload (0.5 kg, 0.001 kg m^2) at link 2's tip turning
with theta2 + w2'(l2), rotors 0.2 and 0.02 kg m^2 turning with theta1 and theta2. With y(q)
all mass coordinates and angles (weights W), M = J^T W J, and the velocity terms
J^T W (d^2 y / dt^2 at q'' = 0) (J by central differences, the bias by a second difference
along q'), generalized forces (tau1 - 1.0 q1') dq1/dq + (tau2 - 0.2 q2') dq2/dq - K q;
tau = +4 N m to 0.6 s, -4 N m after (a step boundary). Classical RK4, fixed step.

Run:  python3 tests/reference/two_link_swing_floating_frame.py [--no-foreshortening]
          [--shapes 5] [--step 1e-4] > run.csv      (about 2 min for 5 shapes)
      python3 tests/reference/compare_two_link_swing.py run.csv
"""
import argparse
import sys

import numpy as np

ARM = dict(l1=0.8, l2=0.6, rho=1.35, EI1=120.0, EI2=60.0, J1=0.2, c1=1.0, J2=0.02, c2=0.2,
           m2=1.2, mp=0.5, Jp=0.001, tau=4.0, t_switch=0.6, t_end=1.2)


class Link:
    """Gauss points, Ritz shapes (x/l)^k (k = 2..P+1), their foreshortening integrals
    H_ij(x) = int_0^x phi_i' phi_j', and the stiffness EI int phi_i'' phi_j''."""

    def __init__(self, length, EI, shapes, gauss=16):
        self.l = length
        xg, wg = np.polynomial.legendre.leggauss(gauss)
        self.x = (xg + 1) * length / 2
        self.wq = wg * length / 2
        k = np.arange(2, shapes + 2)
        X = self.x[:, None] / length
        self.Phi = X**k
        K2 = k[:, None] + k[None, :]
        kk = np.outer(k, k) / length
        self.H = kk * X[:, :, None] ** (K2 - 1) / (K2 - 1)
        self.H_tip = kk / (K2 - 1)
        self.phi_tip = np.ones(shapes)
        self.dphi_tip = k / length
        c = k * (k - 1)
        self.K = EI * np.outer(c, c) / length**3 / (K2 - 3)


def model(shapes, foreshortening, arm=ARM):
    a = arm
    up, fo = Link(a["l1"], a["EI1"], shapes), Link(a["l2"], a["EI2"], shapes)
    p = shapes
    n = 2 + 2 * p
    i_t1, i_e1, i_t2, i_e2 = 0, slice(1, 1 + p), 1 + p, slice(2 + p, 2 + 2 * p)
    W = np.concatenate([np.repeat(a["rho"] * up.wq, 2), [a["m2"]] * 2,
                        np.repeat(a["rho"] * fo.wq, 2), [a["mp"]] * 2,
                        [a["J1"], a["J2"], a["Jp"]]])

    def rot(t):
        return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])

    def frame(link, e):
        """Points and tip of a link in its own frame (root at 0, root tangent along x)."""
        if foreshortening:
            u = -0.5 * np.einsum("kij,i,j->k", link.H, e, e)
            u_tip = -0.5 * e @ link.H_tip @ e
        else:
            u, u_tip = 0.0, 0.0
        pts = np.stack([link.x + u, link.Phi @ e], axis=1)
        return pts, np.array([link.l + u_tip, link.phi_tip @ e])

    def y(q):
        t1, e1, t2, e2 = q[i_t1], q[i_e1], q[i_t2], q[i_e2]
        pts1, tip1 = frame(up, e1)
        pts2, tip2 = frame(fo, e2)
        R1, R2 = rot(t1), rot(t2)
        P1 = R1 @ tip1
        return np.concatenate([(pts1 @ R1.T).ravel(), P1, (P1 + pts2 @ R2.T).ravel(),
                               P1 + R2 @ tip2, [t1, t2, t2 + fo.dphi_tip @ e2]])

    K = np.zeros((n, n))
    K[i_e1, i_e1] = up.K
    K[i_e2, i_e2] = fo.K
    g_q1 = np.zeros(n)
    g_q1[i_t1] = 1
    g_q2 = np.zeros(n)
    g_q2[i_t2], g_q2[i_t1], g_q2[i_e1] = 1, -1, -up.dphi_tip

    def rhs(s, tau):
        q, v = s[:n], s[n:]
        y0 = y(q)
        eps = 1e-6
        J = np.empty((len(y0), n))
        for i in range(n):
            d = np.zeros(n)
            d[i] = eps
            J[:, i] = (y(q + d) - y(q - d)) / (2 * eps)
        vmax = np.max(np.abs(v))
        if vmax > 0:
            h = 1e-4 / vmax
            bias = (y(q + h * v) - 2 * y0 + y(q - h * v)) / h**2
        else:
            bias = np.zeros_like(y0)
        M = J.T @ (W[:, None] * J)
        Q = ((tau - a["c1"] * (g_q1 @ v)) * g_q1 + (tau - a["c2"] * (g_q2 @ v)) * g_q2
             - K @ q - J.T @ (W * bias))
        return np.concatenate([v, np.linalg.solve(M, Q)])

    return n, rhs, g_q1, g_q2


def run(shapes, foreshortening, step, arm=ARM):
    n, rhs, g_q1, g_q2 = model(shapes, foreshortening, arm)
    s = np.zeros(2 * n)
    rows = [(0.0, 0.0, 0.0)]
    steps = int(round(arm["t_end"] / step))
    switch = int(round(arm["t_switch"] / step))
    every = int(round(0.01 / step))
    for k in range(steps):
        tau = arm["tau"] if k < switch else -arm["tau"]
        k1 = rhs(s, tau)
        k2 = rhs(s + step / 2 * k1, tau)
        k3 = rhs(s + step / 2 * k2, tau)
        k4 = rhs(s + step * k3, tau)
        s = s + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % every == 0:
            rows.append(((k + 1) // every * 0.01, g_q1 @ s[:n], g_q2 @ s[:n]))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-foreshortening", action="store_true")
    ap.add_argument("--shapes", type=int, default=5)
    ap.add_argument("--step", type=float, default=1e-4)
    args = ap.parse_args()
    rows = run(args.shapes, not args.no_foreshortening, args.step)
    print(f"# t,q1,q2  (two_link_swing_floating_frame.py: {args.shapes} Ritz shapes per link, "
          f"foreshortening {'off' if args.no_foreshortening else 'on'}, RK4 step {args.step} s)")
    print("t,q1,q2")
    for t, q1, q2 in rows:
        print(f"{t:.2f},{q1:.10f},{q2:.10f}")


if __name__ == "__main__":
    sys.exit(main())
