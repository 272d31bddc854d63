//! Derive stage: the planar serial chain's kinematics and Lagrange's equations, symbolically.
//!
//! Coordinates are absolute angles in the plane: every rigid part of a lumped link and every
//! rigid link has its own, plus the motor-side rotor angle θr of an actuator with internal
//! elasticity. Every point mass then sits at p = Σ_i a_i (cos q_i, sin q_i) with constant
//! a_i, so the kinetic energy is T = ½ Σ_ij C_ij cos(q_i − q_j) q̇_i q̇_j + ½ q̇ᵀ J q̇ with
//! C_ij = Σ_masses m a_i a_j, and Lagrange's equations read
//!   M(q) q̈ + h(q, q̇) + D q̇ + K q + ∂V_g/∂q = B u,
//!   M_ij = C_ij cos(q_i − q_j) + J_ij,   h_i = Σ_j C_ij sin(q_i − q_j) q̇_j².
//! (`tests` derives the same M and h by differentiating T directly.)

use crate::diag::Diagnostic;
use crate::lower::{Bindings, lower};
use crate::model::*;
use crate::sym::{Expr, Var};

/// Position of a point: Σ a_i (cos q_i, sin q_i), a sparse list of (coordinate, a_i).
type Pos = Vec<(usize, Expr)>;
/// A linear form Σ c_i q_i (or of the rates).
type Lin = Vec<(usize, Expr)>;

/// The equations of motion of a model, symbolic in its parameters.
#[derive(Clone, Debug)]
pub struct Derived {
    /// Names of the generalised coordinates, e.g. `motor.angle`, `blade.part2`.
    pub coords: Vec<String>,
    /// Input names, in the order of the columns of `input`.
    pub inputs: Vec<String>,
    /// Output names, in the order of `outputs`.
    pub output_names: Vec<String>,
    /// C_ij of the module docs (parameters only): the configuration-dependent inertia.
    pub chain_inertia: Vec<Vec<Expr>>,
    /// J_ij: constant inertia (rotors, rotary inertia of parts and payloads).
    pub rotary_inertia: Vec<Vec<Expr>>,
    /// K: fictitious-joint springs and reducer elasticity.
    pub stiffness: Vec<Vec<Expr>>,
    /// D: rotor viscous friction and joint damping (Rayleigh dissipation ½ q̇ᵀ D q̇).
    pub damping: Vec<Vec<Expr>>,
    /// V_g(q): gravitational potential energy.
    pub gravity_potential: Expr,
    /// Generalised forces of the inputs: column j is the force vector of input j per unit.
    pub input: Vec<Vec<Expr>>,
    /// Each output as an expression of q (and of q̇ for `.rate`).
    pub outputs: Vec<Expr>,
    /// For each output: true for `.rate` outputs.
    pub output_is_rate: Vec<bool>,
    /// Every point mass: m and its position Σ a_i (cos q_i, sin q_i) as (i, a_i).
    pub point_masses: Vec<(Expr, Vec<(usize, Expr)>)>,
    /// Every rotational inertia: I and its absolute angular velocity Σ c_i q̇_i as (i, c_i).
    pub rotations: Vec<(Expr, Vec<(usize, Expr)>)>,
    /// Per actuator (index into `Model::actuators`): its joint angle `ACTUATOR.angle` as a
    /// linear form Σ c_i q_i, `None` for an actuator not in the chain. A pose fixes these.
    pub joint_angles: Vec<Option<Vec<(usize, Expr)>>>,
    /// Per link (index into `Model::links`): its tip at Σ a_i (cos q_i, sin q_i) as (i, a_i).
    pub link_tips: Vec<Vec<(usize, Expr)>>,
}

/// The linearisation about rest (q = 0, q̇ = 0), symbolic in the parameters:
/// M q̈ + D q̇ + K q = B u,  y = Cq q + Cv q̇.
#[derive(Clone, Debug)]
pub struct Linear {
    /// M, dof × dof, symmetric.
    pub mass: Vec<Vec<Expr>>,
    /// D, dof × dof, the viscous damping matrix.
    pub damping: Vec<Vec<Expr>>,
    /// K, dof × dof, symmetric.
    pub stiffness: Vec<Vec<Expr>>,
    /// B, dof × inputs: generalised force per unit motor torque.
    pub input: Vec<Vec<Expr>>,
    /// Cq, outputs × dof: the outputs' dependence on q.
    pub cq: Vec<Vec<Expr>>,
    /// Cv, outputs × dof: the outputs' dependence on q̇.
    pub cv: Vec<Vec<Expr>>,
}

fn zeros(n: usize, m: usize) -> Vec<Vec<Expr>> {
    vec![vec![Expr::zero(); m]; n]
}

fn add_to(m: &mut [Vec<Expr>], i: usize, j: usize, v: &Expr) {
    if !v.is_zero() {
        m[i][j] = &m[i][j] + v;
    }
}

/// Add c·(Σ e_i x_i)² / 2 as a symmetric quadratic form.
fn add_quadratic(m: &mut [Vec<Expr>], c: &Expr, form: &Lin) {
    for (i, ei) in form {
        for (j, ej) in form {
            add_to(m, *i, *j, &(c * ei * ej));
        }
    }
}

fn scale(form: &Lin, c: &Expr) -> Lin {
    form.iter().map(|(i, e)| (*i, e * c)).collect()
}

fn sub(a: &Lin, b: &Lin) -> Lin {
    let mut v = a.clone();
    v.extend(b.iter().map(|(i, e)| (*i, -e.clone())));
    v
}

/// What the chain walk knows about the body before the next actuator.
#[derive(Clone, Default)]
struct Tip {
    pos: Pos,
    /// Absolute slope of the tip as a linear form of q (empty for the ground).
    slope: Lin,
}

/// Per-link record of its coordinates, for outputs.
#[derive(Clone, Default)]
struct LinkCoords {
    /// Coordinate index of each rigid part (lumped) or of the link (rigid).
    parts: Vec<usize>,
    tip: Tip,
}

/// Per-actuator record, for outputs: joint angle (output side) and reducer torque.
#[derive(Clone)]
struct ActuatorCoords {
    angle: Lin,
    torque: Option<Lin>,
}

/// Rigid-part lengths of a lumped link (one part for a rigid link), as expressions of the
/// link length `l`.
pub fn part_lengths(model: &Model, link: &Link, l: &Expr) -> Result<Vec<Expr>, Diagnostic> {
    let Discretization::Lumped {
        joints,
        layout,
        positions,
        ..
    } = &link.method
    else {
        return Ok(vec![l.clone()]);
    };
    // Joint positions as exact fractions of l where the layout gives them.
    let cuts: Vec<Expr> = match layout {
        Layout::Uniform => (1..=*joints)
            .map(|k| l * Expr::rational(k as i64, *joints as i64 + 1))
            .collect(),
        Layout::Midpoints => {
            // Joints of N = midpoints of the parts of the N−1 layout, from [0, l]. After s
            // steps every boundary is an integer over 2^s, so halving stays exact in integers.
            use num_bigint::BigInt;
            let mut bounds: Vec<BigInt> = vec![BigInt::from(0), BigInt::from(1)];
            for _ in 0..*joints {
                let mut next = Vec::with_capacity(bounds.len() + 1);
                next.push(BigInt::from(0));
                // The midpoint (a+b)/2^(s+1) of a/2^s and b/2^s; the tip 2^s becomes 2^(s+1).
                next.extend(bounds.windows(2).map(|w| &w[0] + &w[1]));
                next.push(&bounds[bounds.len() - 1] * 2);
                bounds = next;
            }
            let den = BigInt::from(1) << *joints;
            bounds[1..bounds.len() - 1]
                .iter()
                .map(|k| l * Expr::from(num_rational::BigRational::new(k.clone(), den.clone())))
                .collect()
        }
        Layout::Explicit => positions
            .iter()
            .map(|q| lower(model, &q.expr, &Bindings::default()))
            .collect::<Result<_, _>>()?,
    };
    let mut out = Vec::with_capacity(cuts.len() + 1);
    let mut prev = Expr::zero();
    for c in cuts.iter().chain(std::iter::once(l)) {
        out.push(c - &prev);
        prev = c.clone();
    }
    Ok(out)
}

/// Derive the equations of motion of a model (its links must be lumped or rigid; the
/// continuous methods have their own assembly).
pub fn derive(model: &Model) -> Result<Derived, Diagnostic> {
    let lo = |q: &Quantity| lower(model, &q.expr, &Bindings::default());
    let mut coords: Vec<String> = Vec::new();
    // Symbolic accumulators are sized once coordinates are known: collect contributions first.
    let mut masses: Vec<(Expr, Pos)> = Vec::new();
    // Every point mass of a serial chain sits at a prefix of the chain's full part vectors
    // plus at most one partial one: (mass, prefix length, partial a). This is what makes
    // C computable in O(n²) instead of O(n³).
    let mut full: Vec<(usize, Expr)> = Vec::new();
    let mut structured: Vec<(Expr, usize, Option<Expr>)> = Vec::new();
    let mut rotors: Vec<(Expr, Lin)> = Vec::new(); // I, ω as a linear form of q̇
    let mut springs: Vec<(Expr, Lin)> = Vec::new();
    let mut dampers: Vec<(Expr, Lin)> = Vec::new();
    let mut forces: Vec<(usize, Lin)> = Vec::new(); // (actuator, work form per unit input)
    let mut link_coords: Vec<LinkCoords> = vec![LinkCoords::default(); model.links.len()];
    let mut act_coords: Vec<Option<ActuatorCoords>> = vec![None; model.actuators.len()];

    let mut tip = Tip::default();
    let mut pending: Option<usize> = None; // actuator waiting for its link
    for item in &model.chain {
        match *item {
            ChainItem::Actuator(a) => {
                let act = &model.actuators[a];
                if let Some(m) = &act.mass {
                    let m = lo(m)?;
                    structured.push((m.clone(), full.len(), None));
                    masses.push((m, tip.pos.clone()));
                }
                pending = Some(a);
            }
            ChainItem::Payload(p) => {
                let pl = &model.payloads[p];
                let m = lo(&pl.mass)?;
                structured.push((m.clone(), full.len(), None));
                masses.push((m, tip.pos.clone()));
                if let Some(i) = &pl.inertia {
                    rotors.push((lo(i)?, tip.slope.clone()));
                }
            }
            ChainItem::Link(li) => {
                let link = &model.links[li];
                let Some(a) = pending.take() else {
                    return Err(Diagnostic::error(
                        link.span,
                        "a link without an actuator before it",
                        "internal: the chain was checked",
                    ));
                };
                let act = &model.actuators[a];
                let n = act
                    .gear
                    .as_ref()
                    .map(lo)
                    .transpose()?
                    .unwrap_or_else(Expr::one);
                // The rotor coordinate comes first, then the link's part angles.
                let rotor = act.has_rotor_coordinate().then(|| {
                    coords.push(format!("{}.rotor", act.name));
                    coords.len() - 1
                });
                let l = lo(&link.length)?;
                let mass = match &link.mass {
                    MassSpec::Total(q) => lo(q)?,
                    MassSpec::PerLength(q) => lo(q)? * &l,
                };
                let lengths = match &link.method {
                    Discretization::Rigid | Discretization::Lumped { .. } => {
                        part_lengths(model, link, &l)?
                    }
                    other => {
                        return Err(Diagnostic::error(
                            link.span,
                            format!(
                                "link `{}` is discretised by {}, which this derivation does not handle",
                                link.name,
                                other.label()
                            ),
                            "only lumped and rigid links here",
                        ));
                    }
                };
                let first = coords.len();
                let from_ground = tip.slope.is_empty();
                for k in 0..lengths.len() {
                    coords.push(if k == 0 && from_ground && rotor.is_none() {
                        format!("{}.angle", act.name)
                    } else if lengths.len() == 1 {
                        format!("{}.angle", link.name)
                    } else {
                        format!("{}.part{}", link.name, k + 1)
                    });
                }
                let parts: Vec<usize> = (first..coords.len()).collect();
                let root_slope = vec![(first, Expr::one())];
                // Joint angle φ = θ_root − θ_prev_tip_slope (output side).
                let phi = sub(&root_slope, &tip.slope);
                // Rotor: absolute angular velocity, torque work, viscous friction.
                let ir = lo(&act.inertia)?;
                let cr = act.viscous.as_ref().map(lo).transpose()?;
                match (rotor, &act.stiffness) {
                    (Some(r), Some(ke)) => {
                        let ke = lo(ke)?;
                        let mut omega = tip.slope.clone();
                        omega.push((r, Expr::one()));
                        rotors.push((ir, omega));
                        if let Some(c) = cr {
                            dampers.push((c, vec![(r, Expr::one())]));
                        }
                        // ½ Ke (θr/n − φ)²: seed eq. 6.4–6.5.
                        let mut stretch = vec![(r, Expr::one() / &n)];
                        stretch.extend(scale(&phi, &-Expr::one()));
                        springs.push((ke.clone(), stretch.clone()));
                        forces.push((a, vec![(r, Expr::one())]));
                        act_coords[a] = Some(ActuatorCoords {
                            angle: vec![(r, Expr::one() / &n)],
                            torque: Some(scale(&stretch, &ke)),
                        });
                    }
                    _ => {
                        // ω_rotor = θ̇_prev + n (θ̇_root − θ̇_prev)
                        let mut omega = tip.slope.clone();
                        omega.extend(scale(&phi, &n));
                        rotors.push((ir, omega));
                        if let Some(c) = cr {
                            dampers.push((c, scale(&phi, &n)));
                        }
                        forces.push((a, scale(&phi, &n)));
                        act_coords[a] = Some(ActuatorCoords {
                            angle: phi,
                            torque: None,
                        });
                    }
                }
                // Rigid parts: mass at the centre, proportional to length.
                let mut pos = tip.pos.clone();
                let rotary = matches!(
                    link.method,
                    Discretization::Lumped {
                        rotary_inertia: true,
                        ..
                    }
                );
                for (k, lk) in lengths.iter().enumerate() {
                    let q = parts[k];
                    let mk = &mass * lk / &l;
                    let mut centre = pos.clone();
                    let half = lk * Expr::rational(1, 2);
                    centre.push((q, half.clone()));
                    structured.push((mk.clone(), full.len(), Some(half)));
                    masses.push((mk.clone(), centre));
                    let own = match (&link.method, &link.inertia) {
                        (Discretization::Rigid, Some(i)) => Some(lo(i)?),
                        (Discretization::Rigid, None) => {
                            Some(&mk * lk * lk * Expr::rational(1, 12))
                        }
                        _ if rotary => Some(&mk * lk * lk * Expr::rational(1, 12)),
                        _ => None,
                    };
                    if let Some(i) = own {
                        rotors.push((i, vec![(q, Expr::one())]));
                    }
                    pos.push((q, lk.clone()));
                    full.push((q, lk.clone()));
                }
                // Fictitious joints: springs and dampers on relative angles.
                if let Discretization::Lumped {
                    joints, stiffness, ..
                } = &link.method
                {
                    let ei = link.ei.as_ref().map(lo).transpose()?.unwrap_or_default();
                    let c = link.joint_damping.as_ref().map(lo).transpose()?;
                    for j in 0..*joints {
                        let rel = vec![(parts[j + 1], Expr::one()), (parts[j], -Expr::one())];
                        let k = match stiffness {
                            StiffnessRule::Seed => &ei * Expr::integer(*joints as i64) / &l,
                            StiffnessRule::Local => {
                                &ei / ((&lengths[j] + &lengths[j + 1]) * Expr::rational(1, 2))
                            }
                        };
                        springs.push((k, rel.clone()));
                        if let Some(c) = &c {
                            dampers.push((c.clone(), rel));
                        }
                    }
                }
                tip = Tip {
                    pos,
                    slope: vec![(parts[parts.len() - 1], Expr::one())],
                };
                link_coords[li] = LinkCoords {
                    parts,
                    tip: tip.clone(),
                };
            }
        }
    }

    let n = coords.len();
    let mut c = zeros(n, n);
    let mut j = zeros(n, n);
    let mut k = zeros(n, n);
    let mut d = zeros(n, n);
    // C_rs over the full part vectors L_r (r ≤ s, indices into `full`):
    //   C_rs = L_r L_s M_{>s} + L_r W_s,  C_rr = L_r² M_{>r} + W2_r,
    // with M_{>s} the mass beyond part s, W_s = Σ m a and W2_s = Σ m a² over the masses whose
    // partial vector is part s.
    let np = full.len();
    let mut bucket = vec![Vec::new(); np + 1];
    let mut w1 = vec![Vec::new(); np];
    let mut w2 = vec![Vec::new(); np];
    for (m, p, partial) in &structured {
        bucket[*p].push(m.clone());
        if let Some(a) = partial {
            w1[*p].push(m * a);
            w2[*p].push(m * a * a);
        }
    }
    let bucket: Vec<Expr> = bucket.into_iter().map(Expr::sum).collect();
    let w1: Vec<Expr> = w1.into_iter().map(Expr::sum).collect();
    let w2: Vec<Expr> = w2.into_iter().map(Expr::sum).collect();
    let mut beyond = vec![Expr::zero(); np];
    for s in (0..np).rev() {
        let next = if s + 1 < np {
            beyond[s + 1].clone()
        } else {
            Expr::zero()
        };
        beyond[s] = next + &bucket[s + 1];
    }
    for s in 0..np {
        let (cs, ls) = (&full[s].0, &full[s].1);
        let tail = ls * &beyond[s] + &w1[s];
        for (cr, lr) in &full[..s] {
            let v = lr * &tail;
            add_to(&mut c, *cr, *cs, &v);
            add_to(&mut c, *cs, *cr, &v);
        }
        add_to(&mut c, *cs, *cs, &(ls * ls * &beyond[s] + &w2[s]));
    }
    for (i, w) in &rotors {
        add_quadratic(&mut j, i, w);
    }
    for (kk, f) in &springs {
        add_quadratic(&mut k, kk, f);
    }
    for (cc, f) in &dampers {
        add_quadratic(&mut d, cc, f);
    }
    let g = model.gravity.as_ref().map(lo).transpose()?;
    let gravity_potential = match &g {
        Some(g) => masses
            .iter()
            .flat_map(|(m, p)| {
                p.iter()
                    .map(move |(i, a)| m * g * a * Expr::coord(*i as u32).sin())
            })
            .sum(),
        None => Expr::zero(),
    };
    let mut input = zeros(n, model.inputs.len());
    for (col, inp) in model.inputs.iter().enumerate() {
        for (a, form) in &forces {
            if *a == inp.actuator {
                for (i, e) in form {
                    add_to(&mut input, *i, col, e);
                }
            }
        }
    }
    let lin_q = |f: &Lin| -> Expr { f.iter().map(|(i, e)| e * Expr::coord(*i as u32)).sum() };
    let mut outputs = Vec::new();
    for o in &model.outputs {
        let y = match &o.signal {
            Signal::ActuatorAngle(a) => act_coords[*a].as_ref().map(|c| lin_q(&c.angle)),
            Signal::OutputTorque(a) => act_coords[*a]
                .as_ref()
                .and_then(|c| c.torque.as_ref())
                .map(lin_q),
            Signal::TipPosition(l) => Some(
                link_coords[*l]
                    .tip
                    .pos
                    .iter()
                    .map(|(i, a)| a * Expr::coord(*i as u32).sin())
                    .sum(),
            ),
            Signal::TipSlope(l) => Some(lin_q(&link_coords[*l].tip.slope)),
            Signal::JointDeflection(l, i) => {
                let p = &link_coords[*l].parts;
                (i + 1 < p.len()).then(|| Expr::coord(p[i + 1] as u32) - Expr::coord(p[*i] as u32))
            }
        };
        let Some(y) = y else {
            return Err(Diagnostic::error(
                o.span,
                format!("output `{}` is not defined for this model", o.name),
                "not available",
            ));
        };
        outputs.push(if o.rate { time_derivative(&y, n) } else { y });
    }
    Ok(Derived {
        coords,
        inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
        output_names: model.outputs.iter().map(|o| o.name.clone()).collect(),
        chain_inertia: c,
        rotary_inertia: j,
        stiffness: k,
        damping: d,
        gravity_potential,
        input,
        outputs,
        output_is_rate: model.outputs.iter().map(|o| o.rate).collect(),
        point_masses: masses,
        rotations: rotors,
        joint_angles: act_coords
            .iter()
            .map(|c| c.as_ref().map(|c| c.angle.clone()))
            .collect(),
        link_tips: link_coords.iter().map(|c| c.tip.pos.clone()).collect(),
    })
}

/// dy/dt = Σ ∂y/∂q_i q̇_i for an expression of q.
fn time_derivative(y: &Expr, n: usize) -> Expr {
    (0..n)
        .map(|i| y.diff(Var::Coord(i as u32)) * Expr::rate(i as u32))
        .sum()
}

fn cos_diff(i: usize, j: usize) -> Expr {
    (Expr::coord(i as u32) - Expr::coord(j as u32)).cos()
}

impl Derived {
    /// Number of generalised coordinates.
    pub fn dof(&self) -> usize {
        self.coords.len()
    }

    /// M(q) = C ∘ cos(q_i − q_j) + J.
    pub fn mass_matrix(&self) -> Vec<Vec<Expr>> {
        let n = self.dof();
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let c = &self.chain_inertia[i][j];
                        let trig = if i == j || c.is_zero() {
                            c.clone()
                        } else {
                            c * cos_diff(i, j)
                        };
                        trig + &self.rotary_inertia[i][j]
                    })
                    .collect()
            })
            .collect()
    }

    /// h(q, q̇)_i = Σ_j C_ij sin(q_i − q_j) q̇_j²: Coriolis and centrifugal terms.
    pub fn velocity_terms(&self) -> Vec<Expr> {
        let n = self.dof();
        (0..n)
            .map(|i| {
                (0..n)
                    .filter(|&j| j != i && !self.chain_inertia[i][j].is_zero())
                    .map(|j| {
                        &self.chain_inertia[i][j]
                            * (Expr::coord(i as u32) - Expr::coord(j as u32)).sin()
                            * Expr::rate(j as u32).powi(2)
                    })
                    .sum()
            })
            .collect()
    }

    /// ∂V_g/∂q: the gravity terms of the equations.
    pub fn gravity_forces(&self) -> Vec<Expr> {
        (0..self.dof())
            .map(|i| self.gravity_potential.diff(Var::Coord(i as u32)))
            .collect()
    }

    /// Positions (m, x, y) of every point mass as trigonometric expressions of q.
    pub fn positions(&self) -> Vec<(Expr, Expr, Expr)> {
        self.point_masses
            .iter()
            .map(|(m, p)| {
                let x = Expr::sum(p.iter().map(|(i, a)| a * Expr::coord(*i as u32).cos()));
                let y = Expr::sum(p.iter().map(|(i, a)| a * Expr::coord(*i as u32).sin()));
                (m.clone(), x, y)
            })
            .collect()
    }

    /// T = ½ Σ m (ẋ² + ẏ²) + ½ Σ I ω², from the positions themselves (not from M).
    pub fn kinetic_energy_cartesian(&self) -> Expr {
        let n = self.dof();
        let translation = self.positions().into_iter().map(|(m, x, y)| {
            let (vx, vy) = (time_derivative(&x, n), time_derivative(&y, n));
            m * (&vx * &vx + &vy * &vy)
        });
        let rotation = self.rotations.iter().map(|(i, w)| {
            let omega = Expr::sum(w.iter().map(|(k, c)| c * Expr::rate(*k as u32)));
            i * &omega * &omega
        });
        Expr::sum(translation.chain(rotation)) * Expr::rational(1, 2)
    }

    /// Kinetic energy T = ½ q̇ᵀ M(q) q̇.
    pub fn kinetic_energy(&self) -> Expr {
        let terms = self
            .mass_matrix()
            .into_iter()
            .enumerate()
            .flat_map(|(i, row)| {
                row.into_iter()
                    .enumerate()
                    .filter(|(_, mij)| !mij.is_zero())
                    .map(move |(j, mij)| mij * Expr::rate(i as u32) * Expr::rate(j as u32))
            });
        Expr::sum(terms) * Expr::rational(1, 2)
    }

    /// Potential energy V = ½ qᵀ K q + V_g(q).
    pub fn potential_energy(&self) -> Expr {
        let springs = self.stiffness.iter().enumerate().flat_map(|(i, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, kij)| !kij.is_zero())
                .map(move |(j, kij)| kij * Expr::coord(i as u32) * Expr::coord(j as u32))
        });
        &self.gravity_potential + Expr::sum(springs) * Expr::rational(1, 2)
    }

    /// The linearisation about rest. Gravity enters as the Hessian of V_g at q = 0.
    pub fn linearize(&self) -> Linear {
        let n = self.dof();
        let at_rest =
            |e: &Expr| e.subs_all(&|v| matches!(v, Var::Coord(_) | Var::Rate(_)).then(Expr::zero));
        // C_ij cos(0) = C_ij.
        let mass = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| &self.chain_inertia[i][j] + &self.rotary_inertia[i][j])
                    .collect()
            })
            .collect();
        let mut stiffness = self.stiffness.clone();
        if !self.gravity_potential.is_zero() {
            let g = self.gravity_forces();
            for (i, gi) in g.iter().enumerate() {
                for (jj, kij) in stiffness[i].iter_mut().enumerate() {
                    *kij = &*kij + at_rest(&gi.diff(Var::Coord(jj as u32)));
                }
            }
        }
        let mut cq = Vec::new();
        let mut cv = Vec::new();
        for (y, rate) in self.outputs.iter().zip(&self.output_is_rate) {
            let var = |i: usize| {
                if *rate {
                    Var::Rate(i as u32)
                } else {
                    Var::Coord(i as u32)
                }
            };
            let row: Vec<Expr> = (0..n).map(|i| at_rest(&y.diff(var(i)))).collect();
            let zero = vec![Expr::zero(); n];
            if *rate {
                cq.push(zero);
                cv.push(row);
            } else {
                cq.push(row);
                cv.push(zero);
            }
        }
        Linear {
            mass,
            damping: self.damping.clone(),
            stiffness,
            input: self.input.clone(),
            cq,
            cv,
        }
    }

    /// Generalised gravity force at rest, ∂V_g/∂q at q = 0: non-zero when rest is not an
    /// equilibrium under gravity.
    pub fn gravity_at_rest(&self) -> Vec<Expr> {
        self.gravity_forces()
            .iter()
            .map(|e| e.subs_all(&|v| matches!(v, Var::Coord(_)).then(Expr::zero)))
            .collect()
    }
}

#[cfg(test)]
mod tests;
