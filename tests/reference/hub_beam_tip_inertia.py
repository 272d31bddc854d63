"""Reference frequencies for tests/ritz_payload_inertia.rs, computed outside flexdyn.

The hub-beam-payload system: a uniform Euler-Bernoulli beam (rho per length, EI, length l)
pinned at x = 0 to a rotor of inertia Ir (y(0) = 0, y'(0) = theta), carrying at x = l a
payload of mass mc and rotary inertia Jc. From T = 1/2 Ir th'^2 + 1/2 int rho y'^2
+ 1/2 mc y'(l)^2 + 1/2 Jc y_x'(l)^2 and V = 1/2 int EI y''^2 (y the total deflection):
    y(0) = 0
    Ir w^2 y'(0) + EI y''(0) = 0        (the rotor)
    EI y''(l) - Jc w^2 y'(l) = 0         (tip moment against the payload's rotary inertia)
    EI y'''(l) + mc w^2 y(l) = 0         (tip shear against the payload's mass)
with y = A cos bx + B sin bx + C cosh bx + D sinh bx and w^2 = EI b^4 / rho. The free
(pole) frequencies are the positive roots b of the 4x4 determinant, found by a sign-change
scan and refined by mpmath.findroot (secant) at 40 digits; every root is checked to be a
simple sign change and the scan step is small against the root spacing (pi/l).

Run:  python3 tests/reference/hub_beam_tip_inertia.py > tests/reference/hub_beam_tip_inertia.csv
(mpmath 1.3.0 was used.)
"""
import mpmath as mp

mp.mp.dps = 40

SETS = {
    # The seed's arm (examples/seed_arm.flex) with a payload rotary inertia of 0.05 kg m^2.
    "seed_jc": dict(ir="0.37568", rho="1.35", l="1.61", ei="77", mc="6.1", jc="0.05"),
    # The seed's arm without payload inertia: the check against the seed's 17.50942188.
    "seed": dict(ir="0.37568", rho="1.35", l="1.61", ei="77", mc="6.1", jc="0"),
    # A second arm: shorter and stiffer, a light hub, a light payload with a large inertia.
    "second": dict(ir="0.05", rho="3", l="1.2", ei="250", mc="2", jc="0.02"),
}
MODES = 4


def det(b, p):
    ir, rho, l, mc, jc = p["ir"], p["rho"], p["l"], p["mc"], p["jc"]
    c, s = mp.cos(b * l), mp.sin(b * l)
    ch, sh = mp.cosh(b * l), mp.sinh(b * l)
    hub = ir * b**3 / rho
    rot = jc * b**3 / rho
    mass = mc * b / rho
    m = mp.matrix(
        [
            [1, 0, 1, 0],
            [-1, hub, 1, hub],
            [-c + rot * s, -s - rot * c, ch - rot * sh, sh - rot * ch],
            [s + mass * c, -c + mass * s, sh + mass * ch, ch + mass * sh],
        ]
    )
    # Divided by cosh^2 so that the values stay of order one at high b.
    return mp.det(m) / ch**2


def roots(p, n):
    p = {k: mp.mpf(v) for k, v in p.items()}
    out = []
    step = mp.pi / p["l"] / 200
    b = step / 10
    f = det(b, p)
    while len(out) < n:
        b2 = b + step
        f2 = det(b2, p)
        if f == 0 or f * f2 < 0:
            r = mp.findroot(lambda x: det(x, p), (b, b2), solver="anderson")
            assert b <= r <= b2, (b, r, b2)
            out.append(r)
        b, f = b2, f2
    return [r**2 * mp.sqrt(p["ei"] / p["rho"]) for r in out]


print("# set,mode,omega_rad_per_s  (tests/reference/hub_beam_tip_inertia.py, mpmath %s, 40 digits)" % mp.__version__)
for name, p in SETS.items():
    for k, w in enumerate(roots(p, MODES), start=1):
        print("%s,%d,%s" % (name, k, mp.nstr(w, 25)))
