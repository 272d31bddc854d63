"""Reference swing of the two-link flexible arm of issue 15, computed outside flexdyn by Exudyn.

The reference (two_link_swing_exudyn.csv): 16 + 16 ANCF cable elements, EA = 1e8 N,
generalized-alpha with spectral radius 0.9, fixed step 2.5e-5 s (13.7 s wall here).

Convergence (`--study`; max |dq1|, max |dq2| in rad over the 121 samples, between two runs):
    step 1e-4 -> 5e-5 (16 el, EA 1e7)             2.5e-06  1.5e-04
    step 5e-5 -> 2.5e-5 (16 el, EA 1e7)           6.3e-07  2.2e-05
    step 5e-5 -> 2.5e-5 (16 el, EA 1e8)           6.6e-07  2.4e-05
    elements 8 -> 16 (step 5e-5, EA 1e7)          9.5e-07  1.5e-04
    elements 16 -> 32 (step 5e-5, EA 1e7)         5.2e-06  3.3e-05
    EA 1e7 -> 1e8 (16 el, step 2.5e-5)            2.8e-06  5.5e-05
    EA 1e8 -> 3e8 (16 el, step 2.5e-5)            2.1e-07  2.1e-05
    rho_inf 0.9 -> 1.0 (16 el, step 5e-5)         7.4e-07  4.1e-06
    rho_inf 0.9 -> 0.6 (16 el, step 5e-5)         1.6e-05  1.0e-04
    Newton modified tol 1e-6 -> full tol 1e-7      2.1e-09  6.0e-09  (EA 1e7, step 1e-4)
So the reference is converged to about 1e-5 rad in q1 and 5e-5 rad in q2 (EA 3e8 could not be
raised further: at EA 1e9 Newton stalls on round-off). q2's larger figures all sit within
0.06 s after a torque step (t = 0.61...0.66): q2 is measured from the upper link's tip
tangent, and the 8 N m step at the elbow rings the upper link's high bending modes there,
which each discretisation (and the integrator's damping of its top modes) renders a little
differently; q1 is insensitive to them. EA above 1e8 changes q1 by 2e-7 rad: the axial
stretch (tension below 100 N, strain below 1e-6) is negligible, as in flexdyn's inextensible
links.

Cross-checks of the model itself: with EI x 1e4 (4 elements, EA 1e9) the run matches an
independent rigid two-link closed form (Lagrange, RK4 at 1e-4 s) to 4e-6 / 7e-6 rad, and
`--lumped N` (flexdyn's lumped links rebuilt from Exudyn rigid bodies, a geometrically exact
chain in both codes) gives two_link_swing_exudyn_lumped4.csv, which flexdyn's
tests/models/two_link_swing_lumped4.flex reproduces to 6e-6 / 4e-5 rad (10 joints: 1e-6 /
2e-5): the chain conventions (q2 from the tip tangent, the rotors, the viscous torques on the
relative rates, the elbow mass, the reaction torque) agree.

Against flexdyn 05c9209 (compare_two_link_swing.py; max |dq1|, max |dq2| against this CSV):
elements(8) 2.2e-3 / 5.0e-3 rad, elements(4) 2.2e-3 / 5.2e-3 (they agree with each other to
2.5e-4); lumped 4 joints 0.024 / 0.042, 10 joints 0.0098 / 0.021 (Exudyn's rigid-part chain:
20 joints 0.0056 / 0.015, 40 joints 0.0031 / 0.0087). The elements gap is not a convention
(the lumped and rigid cross-checks above agree to 1e-5) but flexdyn's floating-frame model: it
keeps the centrifugal softening of each frame and omits foreshortening, so the geometric
stiffness of the links' axial loads is missing. That term is of the same order in the
equations as the elastic ones, not smaller: here the ANCF forearm carries 20-30 N of
centrifugal tension and the folded-back forearm pushes the upper link with up to ~50 N
(N l^2/EI about 0.15-0.25), some 5-10 % of the bending stiffness while the flexible part of
the joint angles is ~0.05 rad. Consistent with that: before the arm is fast (t <= 0.05 s) the
two agree to 2e-6 rad in q1; the gap grows with the rates; and scaling EI by 4 (the same as
swinging twice as slowly) shrinks it 7-8 times (EI x 16: 4e-5 / 1.6e-4), as an error of
second order in the elastic amplitude does, where a first-order modelling difference would
shrink 2-4 times. Decisively, two_link_swing_floating_frame.py (an independent floating-frame
model) reproduces flexdyn's elements(8) to 1e-6 rad in q1 without foreshortening, and this
reference to 6e-5 rad in q1 with it.

The arm (tests/models/two_link_swing_elements.flex, = benches/models/two_link_swing.flex without
joint damping): upper link l1 = 0.8 m, forearm l2 = 0.6 m, both rho = 1.35 kg/m, EI1 = 120,
EI2 = 60 N m^2, horizontal plane (no gravity), starting straight along +x at rest.

The Exudyn model, built here from Exudyn's own items (nothing of flexdyn is used):
- each link: a straight line of ObjectANCFCable2D elements (planar ANCF cable: nodes with
  position and slope vector, Euler-Bernoulli bending EI*kappa with the exact curvature, no
  cross-section rotary inertia, axial stiffness EA, no structural damping). EA is a penalty
  for flexdyn's inextensible beams; the EA study above shows it does not matter.
- the shoulder rotor: a rigid body (NodeRigidBody2D) pinned to ground at the origin
  (ObjectJointRevolute2D), inertia 0.2 kg m^2; its mass sits on the pin and is irrelevant.
  The upper link's first node is clamped to it (ObjectJointGeneric, x, y and rotation z).
- the elbow: a stator body clamped to the upper link's tip, and a rotor body (inertia
  0.02 kg m^2) pinned to the stator, with the forearm's first node clamped to the rotor. The
  actuator's 1.2 kg point mass at the joint is split 0.6 / 0.6 between stator and rotor: both
  sit on the pin, so this is the same point mass (and keeps each body's mass matrix regular).
  The stator has no rotary inertia (the spec's actuator mass is a point mass).
- the payload: a rigid body (0.5 kg, 0.001 kg m^2 about its centre) with its centre at the
  forearm tip, clamped to the tip (position and tangent).
- torques: tau1 on the shoulder rotor's rotation coordinate (reaction on ground); tau2 on the
  elbow rotor and -tau2 on the elbow stator (LoadCoordinate). Viscous joint torques by
  ObjectConnectorCoordinateSpringDamper on the relative rotation rates: 1.0 N m s/rad between
  ground and shoulder rotor, 0.2 N m s/rad between elbow stator and elbow rotor (gear 1: the
  rotor turns with the next link's root; its viscous torque acts on the joint's relative rate).
- the outputs, per the flexdyn spec ("### chain"): q1 = shoulder rotor angle (relative to
  ground); q2 = elbow rotor angle - elbow stator angle, i.e. the forearm's root direction
  relative to the upper link's deflected TIP TANGENT (the stator is clamped to that tangent;
  the script checks the stator angle against atan2 of the tip node's slope vector).
- tau1 = tau2 = +4 N m for t < 0.6 s, then -4 N m, to 1.2 s. The switch is exact: the run is
  two phases, 0 -> 0.6 s with +4 and 0.6 -> 1.2 s with -4, the second starting from the
  first one's final state (generalized-alpha recomputes consistent accelerations there), so
  no step straddles the discontinuity.
- integrator: Exudyn's implicit generalized-alpha (index 3, spectral radius at infinity 0.9
  unless stated), fixed step (no step adaptation), modified Newton with relative tolerance
  1e-6 (full Newton at 1e-7 gives the same to 6e-9 rad at 8x the cost; tighter tolerances
  stall on round-off with EA this large).

Run (Exudyn 1.13.6, `pip install exudyn`):
      python3 tests/reference/two_link_swing_exudyn.py > tests/reference/two_link_swing_exudyn.csv
      python3 tests/reference/two_link_swing_exudyn.py --study    # the study above (~6 min)
      python3 tests/reference/two_link_swing_exudyn.py --lumped 4 > \
          tests/reference/two_link_swing_exudyn_lumped4.csv
Cost on this 2-core machine (shared, single process): 16 + 16 elements at step 1e-4 s (issue
17's setting) take 3.4-4.8 s with modified Newton, 27-39 s with full Newton; the reference
(step 2.5e-5 s, EA 1e8) 14-18 s.
"""
import math
import sys
import time

import exudyn as exu
from exudyn.itemInterface import (
    LoadCoordinate,
    MarkerBodyPosition,
    MarkerBodyRigid,
    MarkerNodeCoordinate,
    NodePoint2DSlope1,
    NodePointGround,
    NodeRigidBody2D,
    ObjectANCFCable2D,
    ObjectConnectorCoordinateSpringDamper,
    ObjectGround,
    ObjectJointGeneric,
    ObjectJointRevolute2D,
    ObjectRigidBody2D,
    SensorNode,
)

ARM = dict(
    l1=0.8, l2=0.6, rho=1.35, EI1=120.0, EI2=60.0,
    J1=0.2, c1=1.0,            # shoulder: rotor inertia, viscous
    J2=0.02, c2=0.2, m2=1.2,   # elbow: rotor inertia, viscous, point mass at the joint
    mp=0.5, Jp=0.001,          # payload at the forearm tip
    tau=4.0, t_switch=0.6, t_end=1.2,
)
SAMPLE = 0.01
CLAMP = [1, 1, 0, 0, 0, 1]  # planar clamp: x, y and rotation about z


def build(n1, n2, EA, arm=ARM, lumped=None):
    """The Exudyn system of the arm with n1, n2 cable elements per link, or, with lumped = N,
    flexdyn's lumped(joints = N, layout = uniform, stiffness = local) links built from Exudyn
    rigid bodies (the cross-check of the chain conventions); returns (mbs, handles)."""
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    a = arm
    ground = mbs.AddObject(ObjectGround())

    def rigid(x, mass, inertia):
        node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[x, 0, 0]))
        body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=mass, inertia=inertia))
        return node, body

    def clamp(body_a, pos_a, body_b, pos_b):
        ma = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body_a, localPosition=pos_a))
        mb = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body_b, localPosition=pos_b))
        mbs.AddObject(ObjectJointGeneric(markerNumbers=[ma, mb], constrainedAxes=CLAMP))

    def pin(body_a, pos_a, body_b, pos_b):
        ma = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body_a, localPosition=pos_a))
        mb = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body_b, localPosition=pos_b))
        mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[ma, mb]))

    def rot(node):  # the rotation coordinate of a NodeRigidBody2D
        return mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=2))

    def cable(x0, length, n, EI):
        """n ANCF cable elements; (root body, root offset, tip body, tip offset, tip node)."""
        h = length / n
        nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[x0 + i * h, 0, 1, 0]))
                 for i in range(n + 1)]
        elems = [mbs.AddObject(ObjectANCFCable2D(
            nodeNumbers=[nodes[i], nodes[i + 1]], length=h, massPerLength=a["rho"],
            bendingStiffness=EI, axialStiffness=EA)) for i in range(n)]
        return elems[0], [0, 0, 0], elems[-1], [h, 0, 0], nodes[-1]

    def parts(x0, length, n, EI):
        """n + 1 equal rigid parts, each a point mass at its centre, pinned end to end with a
        rotational spring EI / (distance between the centres) at each joint."""
        p = length / (n + 1)
        body = [rigid(x0 + (j + 0.5) * p, a["rho"] * p, 0.0) for j in range(n + 1)]
        for j in range(n):
            pin(body[j][1], [p / 2, 0, 0], body[j + 1][1], [-p / 2, 0, 0])
            mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
                markerNumbers=[rot(body[j][0]), rot(body[j + 1][0])], stiffness=EI / p,
                damping=0))
        return body[0][1], [-p / 2, 0, 0], body[-1][1], [p / 2, 0, 0], None

    l1, l2 = a["l1"], a["l2"]
    link = cable if lumped is None else (lambda x0, length, _n, EI: parts(x0, length, lumped, EI))
    n_r1, b_r1 = rigid(0.0, 1.0, a["J1"])            # shoulder rotor (mass on the pin)
    up_root, up_root_at, up_tip, up_tip_at, up_tip_node = link(0.0, l1, n1, a["EI1"])
    n_s2, b_s2 = rigid(l1, a["m2"] / 2, 0.0)         # elbow stator
    n_r2, b_r2 = rigid(l1, a["m2"] / 2, a["J2"])     # elbow rotor
    fo_root, fo_root_at, fo_tip, fo_tip_at, _ = link(l1, l2, n2, a["EI2"])
    n_p, b_p = rigid(l1 + l2, a["mp"], a["Jp"])      # payload

    origin = [0, 0, 0]
    pin(ground, origin, b_r1, origin)
    clamp(b_r1, origin, up_root, up_root_at)
    clamp(up_tip, up_tip_at, b_s2, origin)
    pin(b_s2, origin, b_r2, origin)
    clamp(b_r2, origin, fo_root, fo_root_at)
    clamp(fo_tip, fo_tip_at, b_p, origin)

    # a ground coordinate for the shoulder's viscous torque
    n_gnd = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    m_g = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_gnd, coordinate=0))
    m_r1, m_s2, m_r2 = rot(n_r1), rot(n_s2), rot(n_r2)
    mbs.AddObject(ObjectConnectorCoordinateSpringDamper(markerNumbers=[m_g, m_r1],
                                                        stiffness=0, damping=a["c1"]))
    mbs.AddObject(ObjectConnectorCoordinateSpringDamper(markerNumbers=[m_s2, m_r2],
                                                        stiffness=0, damping=a["c2"]))
    loads = dict(
        tau1=mbs.AddLoad(LoadCoordinate(markerNumber=m_r1, load=a["tau"])),
        tau2=mbs.AddLoad(LoadCoordinate(markerNumber=m_r2, load=a["tau"])),
        tau2_reaction=mbs.AddLoad(LoadCoordinate(markerNumber=m_s2, load=-a["tau"])),
    )
    handles = dict(n_r1=n_r1, n_s2=n_s2, n_r2=n_r2, up_tip=up_tip_node, loads=loads)
    mbs.Assemble()
    return mbs, handles


def settings(t0, t1, step, rho_inf, newton_tol, modified):
    s = exu.SimulationSettings()
    ti = s.timeIntegration
    ti.startTime, ti.endTime = t0, t1
    ti.numberOfSteps = int(round((t1 - t0) / step))
    ti.generalizedAlpha.spectralRadius = rho_inf
    ti.newton.useModifiedNewton = modified
    ti.newton.relativeTolerance = newton_tol
    ti.adaptiveStep = False
    ti.verboseMode = 0
    s.solution.file.write = False
    s.solution.sensors.writePeriod = SAMPLE
    return s


def simulate(n1=16, n2=16, EA=1e8, step=2.5e-5, rho_inf=0.9, newton_tol=1e-6, modified=True,
             arm=ARM, lumped=None):
    """Returns (samples, info): samples is a list of (t, q1, q2) every SAMPLE s; info the wall
    time and the largest mismatch between the elbow stator angle and the upper tip tangent's
    angle atan2(slope) (cables only)."""
    mbs, hd = build(n1, n2, EA, arm, lumped)
    nodes = dict(r1=hd["n_r1"], s2=hd["n_s2"], r2=hd["n_r2"])
    if hd["up_tip"] is not None:
        nodes["tip"] = hd["up_tip"]
    sensors = {k: mbs.AddSensor(SensorNode(nodeNumber=n, storeInternal=True,
                                           outputVariableType=exu.OutputVariableType.Coordinates))
               for k, n in nodes.items()}
    mbs.Assemble()
    rows = {}
    tangent_mismatch = 0.0
    wall = time.perf_counter()
    for phase, (t0, t1, tau) in enumerate([(0.0, arm["t_switch"], arm["tau"]),
                                            (arm["t_switch"], arm["t_end"], -arm["tau"])]):
        if phase > 0:
            mbs.systemData.SetSystemState(mbs.systemData.GetSystemState(),
                                          configuration=exu.ConfigurationType.Initial)
        mbs.SetLoadParameter(hd["loads"]["tau1"], "load", tau)
        mbs.SetLoadParameter(hd["loads"]["tau2"], "load", tau)
        mbs.SetLoadParameter(hd["loads"]["tau2_reaction"], "load", -tau)
        try:
            exu.SolveDynamic(mbs, settings(t0, t1, step, rho_inf, newton_tol, modified))
        except exu.SolverError as e:
            raise RuntimeError(f"Exudyn failed (n={n1},{n2}, lumped={lumped}, EA={EA}, "
                               f"step={step})") from e
        data = {k: mbs.GetSensorStoredData(v) for k, v in sensors.items()}
        for i in range(len(data["r1"])):
            t = data["r1"][i][0]
            k = int(round(t / SAMPLE))
            if abs(t - k * SAMPLE) > 1e-9:
                continue
            # coordinates are displacements from the reference (angle 0, slope (1, 0))
            q1 = data["r1"][i][3]
            th_s2 = data["s2"][i][3]
            q2 = data["r2"][i][3] - th_s2
            if "tip" in data:
                sx, sy = 1.0 + data["tip"][i][3], data["tip"][i][4]
                tangent_mismatch = max(tangent_mismatch, abs(math.atan2(sy, sx) - th_s2))
            rows[k] = (k * SAMPLE, q1, q2)
    wall = time.perf_counter() - wall
    n = int(round(arm["t_end"] / SAMPLE)) + 1
    missing = [k for k in range(n) if k not in rows]
    if missing:
        raise RuntimeError(f"samples missing at {missing[:5]}")
    return [rows[k] for k in range(n)], dict(wall=wall, tangent_mismatch=tangent_mismatch)


def max_dev(a, b):
    return (max(abs(x[1] - y[1]) for x, y in zip(a, b)),
            max(abs(x[2] - y[2]) for x, y in zip(a, b)))


def study():
    """The convergence, EA and integrator study recorded in the docstring: each line compares
    two runs (max |dq1|, max |dq2| over the 121 samples)."""
    cache = {}

    def run(**kw):
        key = tuple(sorted(kw.items()))
        if key not in cache:
            samples, info = simulate(**kw)
            cache[key] = samples
            print(f"  run {kw}: wall {info['wall']:.1f} s, stator vs atan2(tip slope) "
                  f"{info['tangent_mismatch']:.0e}", flush=True)
        return cache[key]

    ref = dict(n1=16, n2=16, EA=1e8, step=2.5e-5, rho_inf=0.9)
    comparisons = [
        ("step 1e-4 -> 5e-5 (16 el, EA 1e7)", dict(ref, EA=1e7, step=1e-4), dict(ref, EA=1e7, step=5e-5)),
        ("step 5e-5 -> 2.5e-5 (16 el, EA 1e7)", dict(ref, EA=1e7, step=5e-5), dict(ref, EA=1e7)),
        ("step 5e-5 -> 2.5e-5 (16 el, EA 1e8)", dict(ref, step=5e-5), ref),
        ("elements 8 -> 16 (step 5e-5, EA 1e7)", dict(ref, n1=8, n2=8, EA=1e7, step=5e-5), dict(ref, EA=1e7, step=5e-5)),
        ("elements 16 -> 32 (step 5e-5, EA 1e7)", dict(ref, EA=1e7, step=5e-5), dict(ref, n1=32, n2=32, EA=1e7, step=5e-5)),
        ("EA 1e7 -> 1e8 (16 el, step 2.5e-5)", dict(ref, EA=1e7), ref),
        ("EA 1e8 -> 3e8 (16 el, step 2.5e-5)", ref, dict(ref, EA=3e8)),
        ("rho_inf 0.9 -> 1.0 (16 el, step 5e-5)", dict(ref, step=5e-5), dict(ref, step=5e-5, rho_inf=1.0)),
        ("rho_inf 0.9 -> 0.6 (16 el, step 5e-5)", dict(ref, step=5e-5), dict(ref, step=5e-5, rho_inf=0.6)),
        ("Newton: modified tol 1e-6 -> full tol 1e-7 (EA 1e7, step 1e-4)", dict(ref, EA=1e7, step=1e-4),
         dict(ref, EA=1e7, step=1e-4, modified=False, newton_tol=1e-7)),
    ]
    for label, a, b in comparisons:
        d1, d2 = max_dev(run(**a), run(**b))
        print(f"{label:45s} max |dq1| {d1:.1e}  max |dq2| {d2:.1e}", flush=True)


def write_csv(samples, header, out=sys.stdout):
    print(header, file=out)
    print("t,q1,q2", file=out)
    for t, q1, q2 in samples:
        print(f"{t:.2f},{q1:.10f},{q2:.10f}", file=out)


def main():
    if "--study" in sys.argv:
        study()
        return
    if "--lumped" in sys.argv:
        n = int(sys.argv[sys.argv.index("--lumped") + 1])
        samples, info = simulate(lumped=n)
        write_csv(samples, f"# t,q1,q2  (two_link_swing_exudyn.py --lumped {n}: Exudyn "
                  f"{exu.__version__}, rigid parts, step 2.5e-5 s)")
        print(f"wall {info['wall']:.2f} s", file=sys.stderr)
        return
    samples, info = simulate()
    write_csv(samples, f"# t,q1,q2  (tests/reference/two_link_swing_exudyn.py: Exudyn "
              f"{exu.__version__}, ANCFCable2D 16+16 elements, EA 1e8 N, generalized-alpha "
              f"rho_inf 0.9, fixed step 2.5e-5 s, exact switch at 0.6 s; angles in rad)")
    print(f"wall {info['wall']:.2f} s, stator-tangent mismatch {info['tangent_mismatch']:.1e}",
          file=sys.stderr)


if __name__ == "__main__":
    main()
