"""Reference zeros for tests/exact_payload_inertia.rs, computed outside flexdyn.

The hub-beam-payload system of hub_beam_tip_inertia.py (uniform Euler-Bernoulli beam, rho
per length, EI, length l, pinned at x = 0 to a rotor, tip payload of mass mc and rotary
inertia Jc), in the Laplace domain: EI y'''' + rho s^2 y = 0 with y the total deflection.

Zeros of the tip position y(l)/T: the input torque is free, so the rotor's equation only
says what torque is needed and drops out (with it Ir and theta = y'(0)); what is left is
    y(0) = 0                             (the pin)
    y(l) = 0                             (the output is zero)
    EI y''(l) + Jc s^2 y'(l) = 0         (tip moment against the payload's rotary inertia)
    EI y'''(l) - mc s^2 y(l) = 0         (tip shear against the payload's mass)
Zeros of the tip slope y'(l)/T: the same with y'(l) = 0 in place of y(l) = 0.
Zeros of the rotor angle (colocated): the rotor held, y(0) = y'(0) = 0, and the two tip
conditions. Each is a 4x4 determinant in a basis of y'''' = beta^4 y, beta^4 = -rho s^2/EI:
  * s = sigma real (a real pair +-sigma): beta^4 < 0, beta = b(+-1 + i), b = a/sqrt(2),
    a = (rho sigma^2/EI)^(1/4); the real basis e^(+-bx) cos bx, e^(+-bx) sin bx;
  * s = i omega (an imaginary pair +-i omega): beta^4 = a^4 > 0, a = (rho omega^2/EI)^(1/4);
    the real basis cos ax, sin ax, cosh ax, sinh ax.
The determinant is then real; its sign changes are scanned (in u = b l resp. v = a l, step
pi/100, small against the root spacing ~pi) and each root refined by mpmath.findroot
(anderson, a bracketing solver) at 40 digits. Zeros off both axes (complex s^2) are not
looked for here: the Rust code counts them by the argument principle.

Run:  python3 tests/reference/hub_beam_tip_zeros.py > tests/reference/hub_beam_tip_zeros.csv
(mpmath 1.3.0 was used.)
"""
import mpmath as mp

mp.mp.dps = 40

SETS = {
    # As hub_beam_tip_inertia.py: the seed's arm with Jc = 0.05 kg m^2, and a second arm.
    "seed_jc": dict(ir="0.37568", rho="1.35", l="1.61", ei="77", mc="6.1", jc="0.05"),
    "second": dict(ir="0.05", rho="3", l="1.2", ei="250", mc="2", jc="0.02"),
    # A payload whose rotary inertia dominates (Jc/(rho l^3) = 0.36): the imaginary pair
    # comes down among the lowest zeros.
    "heavy_jc": dict(ir="0.37568", rho="1.35", l="1.61", ei="77", mc="6.1", jc="2"),
    # The seed's arm itself (Jc = 0): its tip slope zeros.
    "seed": dict(ir="0.37568", rho="1.35", l="1.61", ei="77", mc="6.1", jc="0"),
}
# Scan range in u = b l (real pairs) and v = a l (imaginary pairs).
U_MAX = 20
V_MAX = 20


def tip_rows(p, s, d):
    """Rows y(0), y(l), EI y''(l) + Jc s^2 y'(l), EI y'''(l) - mc s^2 y(l) for one basis
    function given by its derivatives d(n, x)."""
    l, ei, mc, jc = p["l"], p["ei"], p["mc"], p["jc"]
    return [
        d(0, 0),
        d(0, l),
        ei * d(2, l) + jc * s * s * d(1, l),
        ei * d(3, l) - mc * s * s * d(0, l),
    ]


def slope_rows(p, s, d):
    """As tip_rows with the output y'(l) = 0 in place of y(l) = 0."""
    l, ei, mc, jc = p["l"], p["ei"], p["mc"], p["jc"]
    return [
        d(0, 0),
        d(1, l),
        ei * d(2, l) + jc * s * s * d(1, l),
        ei * d(3, l) - mc * s * s * d(0, l),
    ]


def colocated_rows(p, s, d):
    l, ei, mc, jc = p["l"], p["ei"], p["mc"], p["jc"]
    return [
        d(0, 0),
        d(1, 0),
        ei * d(2, l) + jc * s * s * d(1, l),
        ei * d(3, l) - mc * s * s * d(0, l),
    ]


def exp_basis(beta):
    """Re and Im of e^(beta x): d^n/dx^n = Re/Im of beta^n e^(beta x)."""
    def re(n, x):
        return mp.re(beta**n * mp.exp(beta * x))

    def im(n, x):
        return mp.im(beta**n * mp.exp(beta * x))

    return [re, im]


def det_real_pair(p, u, rows):
    """Determinant at s = sigma with b l = u."""
    b = u / p["l"]
    a = b * mp.sqrt(2)
    sigma = a * a * mp.sqrt(p["ei"] / p["rho"])
    basis = exp_basis(mp.mpc(b, b)) + exp_basis(mp.mpc(-b, b))
    m = mp.matrix([rows(p, sigma, d) for d in basis]).T
    # Divided by e^(2u) (a positive factor) so that the values stay moderate.
    return mp.det(m) / mp.exp(2 * u)


def det_imaginary_pair(p, v, rows):
    """Determinant at s = i omega with a l = v."""
    a = v / p["l"]
    s = mp.mpc(0, a * a * mp.sqrt(p["ei"] / p["rho"]))
    # cos, sin = Re, Im of e^(iax); cosh, sinh from e^(+-ax).
    def cosh(n, x):
        return a**n * (mp.cosh(a * x) if n % 2 == 0 else mp.sinh(a * x))

    def sinh(n, x):
        return a**n * (mp.sinh(a * x) if n % 2 == 0 else mp.cosh(a * x))

    basis = exp_basis(mp.mpc(0, a)) + [cosh, sinh]
    # s^2 = -omega^2 is real: every row is real.
    m = mp.matrix([[mp.re(x) for x in rows(p, s, d)] for d in basis]).T
    return mp.det(m) / mp.cosh(v)


def roots(f, top):
    out = []
    step = mp.pi / 100
    x = step / 2
    fx = f(x)
    while x < top:
        x2 = x + step
        f2 = f(x2)
        if fx == 0:
            out.append(x)
        elif fx * f2 < 0:
            out.append(mp.findroot(f, (x, x2), solver="anderson"))
        x, fx = x2, f2
    return out


def main():
    print("# set,kind,index,value  (tests/reference/hub_beam_tip_zeros.py, mpmath 1.3.0, "
          "40 digits; tip_real, slope_real: +-sigma in 1/s, tip_imaginary, slope_imaginary "
          "and colocated: +-i omega in rad/s)")
    for name, raw in SETS.items():
        p = {k: mp.mpf(v) for k, v in raw.items()}
        w = mp.sqrt(p["ei"] / p["rho"]) / p["l"] ** 2
        real = roots(lambda u: det_real_pair(p, u, tip_rows), U_MAX)
        imag = roots(lambda v: det_imaginary_pair(p, v, tip_rows), V_MAX)
        col = roots(lambda v: det_imaginary_pair(p, v, colocated_rows), V_MAX)
        slope_real = roots(lambda u: det_real_pair(p, u, slope_rows), U_MAX)
        slope_imag = roots(lambda v: det_imaginary_pair(p, v, slope_rows), V_MAX)
        for kind, xs, conv in [
            ("tip_real", real, lambda u: 2 * u * u * w),
            ("tip_imaginary", imag, lambda v: v * v * w),
            ("colocated", col, lambda v: v * v * w),
            ("slope_real", slope_real, lambda u: 2 * u * u * w),
            ("slope_imaginary", slope_imag, lambda v: v * v * w),
        ]:
            for i, x in enumerate(xs):
                print(f"{name},{kind},{i + 1},{mp.nstr(conv(x), 30)}")


if __name__ == "__main__":
    main()
