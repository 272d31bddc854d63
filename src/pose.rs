//! Operating-point stage: a pose of the chain's joints (`--at`), the static equilibrium
//! there (Newton on K q + g(q) = B τ with the commanded joint angles held), and the
//! linearisation of the equations of motion about it.
//!
//! The equations are M(q) q̈ + h(q, q̇) + D q̇ + K q + g(q) = B u (`flexdyn_dsl::derive`).
//! h is quadratic in q̇, so about a static point (q*, q̇ = 0, u*) the linearisation is
//!   M(q*) δq̈ + D δq̇ + (K + ∂g/∂q(q*)) δq = B δu,   δy = ∂y/∂q(q*) δq + ∂y/∂q̇(q*) δq̇,
//! gravity's stiffness ∂g/∂q included (negative for a mass above its pivot).
//!
//! **The operating point.** A pose gives the joint angle (`ACTUATOR.angle`, a linear form of
//! q) of every actuator that has an input; unnamed ones are at 0. The unknowns are q and one
//! holding torque per such actuator:
//!   K q + g(q) − B_c τ = 0,   A q = pose,
//! solved by Newton's method with the Jacobian [[K + ∂g/∂q, −B_c], [A, 0]] and a step halved
//! until the residual falls. Converged when the residual is below [`TOLERANCE`] relative to
//! the size of the forces in it (and the joint equations to [`TOLERANCE`] rad); at most
//! [`MAX_ITERATIONS`] steps, else an error. Without gravity g = 0 and the equations are
//! linear: every spring is relaxed at the pose and τ = 0. An actuator without an input holds
//! nothing: its joint is free, and a pose that names it is refused.
//!
//! Lumped and rigid links; a chain of several links with continuous ones goes through
//! [`crate::chain`] (no gravity there yet: its pose is the relaxed one).

use crate::pipeline::{Failure, NumericModel, eval_matrix};
use flexdyn_dsl::derive::{self, Derived};
use flexdyn_dsl::model::{Discretization, Model};
use flexdyn_dsl::sym::{Env, Expr, Var};
use flexdyn_dsl::units::Dim;
use nalgebra::{DMatrix, DVector};

/// Relative residual at which the equilibrium is accepted.
pub const TOLERANCE: f64 = 1e-12;
/// Newton steps before the equilibrium is given up.
pub const MAX_ITERATIONS: usize = 50;

/// Commanded joint angles: (index into `Model::actuators`, angle in rad).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pose {
    /// The joints the pose names; every other commanded joint is at 0.
    pub joints: Vec<(usize, f64)>,
}

impl Pose {
    /// Every joint at 0 (rest).
    pub fn rest() -> Pose {
        Pose::default()
    }

    /// Read `--at`: `"shoulder=0.3, elbow=-30 [deg]"` — actuator names, each with an angle in
    /// rad or with a unit of angle (read by the language's own unit parser).
    pub fn parse(text: &str, model: &Model) -> Result<Pose, Failure> {
        let usage = |m: String| Failure::Usage(format!("--at `{text}`: {m}"));
        let mut joints: Vec<(usize, f64)> = Vec::new();
        for entry in text.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let Some((name, value)) = entry.split_once('=') else {
                return Err(usage(format!(
                    "`{entry}`: expected ACTUATOR=ANGLE, e.g. `elbow=-30 [deg]`"
                )));
            };
            let name = name.trim();
            let Some(a) = model.actuators.iter().position(|a| a.name == name) else {
                let known: Vec<&str> = model.actuators.iter().map(|a| a.name.as_str()).collect();
                return Err(usage(format!(
                    "no actuator `{name}` (the model's actuators: {})",
                    known.join(", ")
                )));
            };
            if joints.iter().any(|(j, _)| *j == a) {
                return Err(usage(format!("`{name}` is given twice")));
            }
            let angle = quantity(value, Some(Dim::NONE), "an angle")
                .map_err(|m| usage(format!("`{name}`: {m}")))?;
            joints.push((a, angle));
        }
        Ok(Pose { joints })
    }

    fn angle(&self, actuator: usize) -> f64 {
        self.joints
            .iter()
            .find(|(a, _)| *a == actuator)
            .map_or(0.0, |(_, v)| *v)
    }
}

/// The static equilibrium a linearisation is taken about (in `analyze --json` as
/// `operating_point`: `pose` and `holding_torques` as name → value maps, `tip_displacement`
/// as link → [dx, dy], `q`, `iterations`, `residual`).
#[derive(Clone, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Every commanded joint (actuator name, angle in rad), in the chain's order.
    pub pose: Vec<(String, f64)>,
    /// The coordinates there, q* (the model's coordinate order).
    pub q: Vec<f64>,
    /// Holding torque of each input (input name, N·m; 0 without gravity).
    pub holding: Vec<(String, f64)>,
    /// Every output of the model at q* (q̇ = 0), in the model's order.
    pub outputs: Vec<f64>,
    /// Per link (name, dx, dy in m): how far gravity moves its tip from where it is at the
    /// same pose with every spring relaxed (0 without gravity).
    pub tip_displacement: Vec<(String, f64, f64)>,
    /// Newton steps taken.
    pub iterations: usize,
    /// Final residual, relative ([`TOLERANCE`] or below).
    pub residual: f64,
}

impl serde::Serialize for OperatingPoint {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{SerializeMap, SerializeStruct};
        struct Named<'a, T>(&'a [T]);
        impl serde::Serialize for Named<'_, (String, f64)> {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                let mut m = s.serialize_map(Some(self.0.len()))?;
                for (k, v) in self.0 {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }
        impl serde::Serialize for Named<'_, (String, f64, f64)> {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                let mut m = s.serialize_map(Some(self.0.len()))?;
                for (k, x, y) in self.0 {
                    m.serialize_entry(k, &[x, y])?;
                }
                m.end()
            }
        }
        let mut st = s.serialize_struct("OperatingPoint", 7)?;
        st.serialize_field("pose", &Named(&self.pose))?;
        st.serialize_field("holding_torques", &Named(&self.holding))?;
        st.serialize_field("tip_displacement", &Named(&self.tip_displacement))?;
        st.serialize_field("q", &self.q)?;
        st.serialize_field("outputs", &self.outputs)?;
        st.serialize_field("iterations", &self.iterations)?;
        st.serialize_field("residual", &self.residual)?;
        st.end()
    }
}

/// The equations of a lumped/rigid chain, numerically, at the file's parameter values.
struct Statics<'a> {
    d: &'a Derived,
    params: Vec<f64>,
    /// ∂V_g/∂q and its Jacobian, symbolic (empty without gravity).
    g: Vec<Expr>,
    dg: Vec<Vec<(usize, Expr)>>,
}

impl Statics<'_> {
    fn env<'e>(&'e self, q: &'e [f64], qd: &'e [f64]) -> Env<'e> {
        Env {
            params: &self.params,
            q,
            qd,
            t: 0.0,
        }
    }

    fn gravity(&self, q: &[f64]) -> DVector<f64> {
        let n = self.d.dof();
        let env = self.env(q, &[]);
        DVector::from_fn(n, |i, _| self.g.get(i).map_or(0.0, |e| e.eval(&env)))
    }

    fn gravity_stiffness(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.d.dof();
        let env = self.env(q, &[]);
        let mut h = DMatrix::zeros(n, n);
        for (i, row) in self.dg.iter().enumerate() {
            for (j, e) in row {
                h[(i, *j)] = e.eval(&env);
            }
        }
        h
    }
}

/// The linear model `analyze` uses: about `pose` when one is given, and about the rest
/// pose's static equilibrium when a lumped or rigid chain is under gravity (the arm held
/// where its joints are at 0); otherwise about rest, as [`crate::pipeline::linear_model`].
pub fn linear_model_posed(
    model: &Model,
    pose: Option<&Pose>,
) -> Result<(NumericModel, Option<OperatingPoint>), Failure> {
    let chain = model.links.iter().all(|l| {
        matches!(
            l.method,
            Discretization::Rigid | Discretization::Lumped { .. }
        )
    });
    match pose {
        Some(p) => linear_model_at(model, p).map(|(nm, op)| (nm, Some(op))),
        None if (chain || crate::chain::applies(model)) && model.gravity_value() != 0.0 => {
            linear_model_at(model, &Pose::rest()).map(|(nm, op)| (nm, Some(op)))
        }
        None => crate::pipeline::linear_model(model).map(|nm| (nm, None)),
    }
}

/// Derive, find the static equilibrium at `pose`, and linearise there (stable or not).
pub fn equilibrium(model: &Model, pose: &Pose) -> Result<(NumericModel, OperatingPoint), Failure> {
    if crate::chain::applies(model) {
        return chain_equilibrium(model, pose);
    }
    if let Some(l) = model.links.iter().find(|l| {
        !matches!(
            l.method,
            Discretization::Rigid | Discretization::Lumped { .. }
        )
    }) {
        return Err(Failure::Usage(format!(
            "--at: link `{}` is discretised by {}: a single continuous link is linearised about \
             rest only (its pose is a rotation of the whole arm); with gravity or a pose, use \
             `--method lumped:N`",
            l.name,
            l.method.label()
        )));
    }
    let d = derive::derive(model)?;
    let n = d.dof();
    let params = model.param_values();
    let k = eval_matrix(&d.stiffness, &params, n, n)?;
    let b = eval_matrix(&d.input, &params, n, model.inputs.len())?;
    let commanded = commanded(model, pose)?;
    let nc = commanded.len();
    let mut a = DMatrix::zeros(nc, n);
    for (r, (act, _)) in commanded.iter().enumerate() {
        let form = d.joint_angles[*act].as_ref().ok_or_else(|| {
            Failure::Usage(format!(
                "--at: actuator `{}` is not in the chain",
                model.actuators[*act].name
            ))
        })?;
        let env = Env {
            params: &params,
            q: &[],
            qd: &[],
            t: 0.0,
        };
        for (i, c) in form {
            a[(r, *i)] += c.eval(&env);
        }
    }
    let (g, dg) = if d.gravity_potential.is_zero() {
        (Vec::new(), Vec::new())
    } else {
        let g = d.gravity_forces();
        let dg = g
            .iter()
            .map(|gi| {
                (0..n)
                    .filter_map(|j| {
                        let e = gi.diff(Var::Coord(j as u32));
                        (!e.is_zero()).then_some((j, e))
                    })
                    .collect()
            })
            .collect();
        (g, dg)
    };
    let st = Statics {
        d: &d,
        params,
        g,
        dg,
    };
    let mut problem = Problem::new(pose, &commanded, k, &b, a);
    let none = |_: &[f64]| Ok(DVector::zeros(n));
    let flat = |_: &[f64]| Ok(DMatrix::zeros(n, n));
    let relaxed = problem.solve(DVector::zeros(n + nc), &none, &flat)?;
    // The largest generalised gravity force the chain can exert: at q = 0 every part is
    // horizontal, so each entry is at its largest.
    problem.weight = if st.g.is_empty() {
        0.0
    } else {
        st.gravity(&vec![0.0; n]).amax()
    };
    let (x, iterations, residual) =
        problem.solve(relaxed.0.clone(), &|q| Ok(st.gravity(q)), &|q| {
            Ok(st.gravity_stiffness(q))
        })?;
    let q: Vec<f64> = x.rows(0, n).iter().copied().collect();
    let tau = x.rows(n, nc);

    // The linearisation at q*.
    let env = st.env(&q, &[]);
    let zeros_qd = vec![0.0; n];
    let mass = DMatrix::from_fn(n, n, |i, j| {
        let c = &d.chain_inertia[i][j];
        let trig = if i == j { 1.0 } else { (q[i] - q[j]).cos() };
        c.eval(&env) * trig + d.rotary_inertia[i][j].eval(&env)
    });
    let kl = &problem.k + st.gravity_stiffness(&q);
    let no = model.outputs.len();
    let mut cq = DMatrix::zeros(no, n);
    let mut cv = DMatrix::zeros(no, n);
    let env_v = st.env(&q, &zeros_qd);
    for (r, (y, rate)) in d.outputs.iter().zip(&d.output_is_rate).enumerate() {
        for i in 0..n {
            let v = if *rate {
                Var::Rate(i as u32)
            } else {
                Var::Coord(i as u32)
            };
            let e = y.diff(v);
            if e.is_zero() {
                continue;
            }
            let x = e.eval(&env_v);
            if *rate {
                cv[(r, i)] = x;
            } else {
                cq[(r, i)] = x;
            }
        }
    }
    let nm = NumericModel {
        coords: d.coords.clone(),
        inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
        outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
        m: mass,
        d: eval_matrix(&d.damping, &st.params, n, n)?,
        k: kl,
        b,
        cq,
        cv,
    };
    if nm.m.iter().chain(nm.k.iter()).any(|x| !x.is_finite()) {
        return Err(Failure::Numeric(
            "the linearisation at the pose is not finite".into(),
        ));
    }
    let holding = holding(model, &commanded, &tau.clone_owned());
    let tip = |x: &DVector<f64>, l: usize| -> (f64, f64) {
        let env = st.env(&[], &[]);
        d.link_tips[l].iter().fold((0.0, 0.0), |(px, py), (i, c)| {
            let c = c.eval(&env);
            (px + c * x[*i].cos(), py + c * x[*i].sin())
        })
    };
    let tip_displacement = (0..model.links.len())
        .filter(|l| !d.link_tips[*l].is_empty())
        .map(|l| {
            let (x1, y1) = tip(&x, l);
            let (x0, y0) = tip(&relaxed.0, l);
            (model.links[l].name.clone(), x1 - x0, y1 - y0)
        })
        .collect();
    let op = OperatingPoint {
        pose: pose_names(model, pose, &commanded),
        outputs: d
            .outputs
            .iter()
            .map(|y| y.eval(&st.env(&q, &zeros_qd)))
            .collect(),
        q,
        holding,
        tip_displacement,
        iterations,
        residual,
    };
    Ok((nm, op))
}

/// [`equilibrium`], refused when the operating point is unstable: above its pivots an arm's
/// gravity stiffness is negative and K + ∂g/∂q indefinite, and the modal analysis needs a
/// stable (or neutral) point.
pub fn linear_model_at(
    model: &Model,
    pose: &Pose,
) -> Result<(NumericModel, OperatingPoint), Failure> {
    let (nm, op) = equilibrium(model, pose)?;
    // In the mass metric (generalised eigenvalues ω²): the signs are those of K + ∂g/∂q, and
    // the sizes comparable with the stiff modes'. A plain eigenvalue of K + ∂g/∂q would be
    // judged against ‖K‖ in units that mix coordinates (a −9 s⁻² gravity mode of the
    // two-link arm's elements had an eigenvalue below 1e-9 ‖K‖ and passed as stable).
    let sym = (&nm.k + nm.k.transpose()) * 0.5;
    let (w2, _) = crate::pipeline::mass_normalised_modes(&nm.m, &sym)?;
    let lowest = w2.min();
    if lowest < -1e-9 * w2.amax() {
        return Err(Failure::Numeric(format!(
            "the pose is an unstable equilibrium: with gravity's stiffness, K + ∂g/∂q has the \
             negative generalised eigenvalue ω² = {lowest:.4e} s⁻² (the arm is held above its \
             pivots and would fall); the linear analysis needs a stable operating point \
             (simulate it instead)"
        )));
    }
    Ok((nm, op))
}

/// The commanded joints of a pose: one input per actuator (the first that names it), as
/// (actuator, input column) in the chain's order; a pose that names an actuator without an
/// input is refused (nothing holds its joint).
fn commanded(model: &Model, pose: &Pose) -> Result<Vec<(usize, usize)>, Failure> {
    let mut commanded: Vec<(usize, usize)> = Vec::new();
    for (col, inp) in model.inputs.iter().enumerate() {
        if !commanded.iter().any(|(a, _)| *a == inp.actuator) {
            commanded.push((inp.actuator, col));
        }
    }
    commanded.sort_by_key(|(a, _)| {
        model
            .chain
            .iter()
            .position(|c| *c == flexdyn_dsl::model::ChainItem::Actuator(*a))
    });
    for (a, _) in &pose.joints {
        if !commanded.iter().any(|(c, _)| c == a) {
            return Err(Failure::Usage(format!(
                "--at: actuator `{}` has no input, so nothing holds its joint (give it an \
                 `input NAME = {}.torque`)",
                model.actuators[*a].name, model.actuators[*a].name
            )));
        }
    }
    Ok(commanded)
}

/// Each input's holding torque τ (0 for an input that commands no joint).
fn holding(model: &Model, commanded: &[(usize, usize)], tau: &DVector<f64>) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = model.inputs.iter().map(|i| (i.name.clone(), 0.0)).collect();
    for (r, (_, col)) in commanded.iter().enumerate() {
        out[*col].1 = tau[r];
    }
    out
}

/// The commanded joints' names and angles.
fn pose_names(model: &Model, pose: &Pose, commanded: &[(usize, usize)]) -> Vec<(String, f64)> {
    commanded
        .iter()
        .map(|(a, _)| (model.actuators[*a].name.clone(), pose.angle(*a)))
        .collect()
}

/// Gravity's generalised force (T = a vector) or its Jacobian (a matrix) at q.
type Gravity<'a, T> = dyn Fn(&[f64]) -> Result<T, Failure> + 'a;

/// The static problem at a pose in x = (q, τ): K q + g(q) − B_c τ = 0, A q = pose.
struct Problem {
    k: DMatrix<f64>,
    /// Columns of B of the commanded actuators (one input each).
    bc: DMatrix<f64>,
    /// Rows: the commanded joints' angles as linear forms of q.
    a: DMatrix<f64>,
    target: DVector<f64>,
    /// The size of the forces gravity can exert, for the relative residual (not g(x)
    /// itself: hanging straight down it vanishes).
    weight: f64,
}

impl Problem {
    fn new(
        pose: &Pose,
        commanded: &[(usize, usize)],
        k: DMatrix<f64>,
        b: &DMatrix<f64>,
        a: DMatrix<f64>,
    ) -> Problem {
        let nc = commanded.len();
        let mut bc = DMatrix::zeros(k.nrows(), nc);
        let mut target = DVector::zeros(nc);
        for (r, (act, col)) in commanded.iter().enumerate() {
            bc.set_column(r, &b.column(*col));
            target[r] = pose.angle(*act);
        }
        Problem {
            k,
            bc,
            a,
            target,
            weight: 0.0,
        }
    }

    /// Newton from `x` with Jacobian [[K + ∂g/∂q, −B_c], [A, 0]] and a step halved until the
    /// residual falls, for gravity's generalised force `g(q)` and its Jacobian `dg(q)`.
    /// Returns (x, steps, relative residual: the forces' against the forces in play, the
    /// joint equations' in rad).
    fn solve(
        &self,
        mut x: DVector<f64>,
        g: &Gravity<'_, DVector<f64>>,
        dg: &Gravity<'_, DMatrix<f64>>,
    ) -> Result<(DVector<f64>, usize, f64), Failure> {
        let (n, nc) = (self.k.nrows(), self.target.len());
        let residual = |x: &DVector<f64>| -> Result<(DVector<f64>, f64), Failure> {
            let q = x.rows(0, n).clone_owned();
            let held = &self.bc * x.rows(n, nc);
            let f = &self.k * &q + g(q.as_slice())? - &held;
            let scale = self.weight + self.k.amax() * q.amax() + held.amax();
            let c = &self.a * &q - &self.target;
            let mut r = DVector::zeros(n + nc);
            r.rows_mut(0, n).copy_from(&f);
            r.rows_mut(n, nc).copy_from(&c);
            let rel = if f.amax() == 0.0 {
                c.amax()
            } else {
                (f.amax() / scale.max(f64::MIN_POSITIVE)).max(c.amax())
            };
            Ok((r, rel))
        };
        let (mut r, mut err) = residual(&x)?;
        for it in 0..=MAX_ITERATIONS {
            if err <= TOLERANCE {
                return Ok((x, it, err));
            }
            if it == MAX_ITERATIONS {
                break;
            }
            let q: Vec<f64> = x.rows(0, n).iter().copied().collect();
            let mut j = DMatrix::zeros(n + nc, n + nc);
            j.view_mut((0, 0), (n, n)).copy_from(&(&self.k + dg(&q)?));
            j.view_mut((0, n), (n, nc)).copy_from(&(-&self.bc));
            j.view_mut((n, 0), (nc, n)).copy_from(&self.a);
            let step = flexdyn_runtime::linalg::lu("the static equilibrium's Jacobian", j)
                .and_then(|lu| lu.solve_vector(&(-&r)))
                .map_err(|e| Failure::Numeric(format!("no static equilibrium at the pose: {e}")))?;
            let mut t = 1.0;
            loop {
                let trial = &x + &step * t;
                let (rt, et) = residual(&trial)?;
                if rt.norm() < r.norm() || t < 1e-6 {
                    x = trial;
                    r = rt;
                    err = et;
                    break;
                }
                t *= 0.5;
            }
        }
        Err(Failure::Numeric(format!(
            "no static equilibrium found at the pose: Newton's method stopped after \
             {MAX_ITERATIONS} steps with a relative residual of {err:.1e} (tolerance \
             {TOLERANCE:.0e}); the arm may be too soft to hold this pose"
        )))
    }
}

/// A value written on the command line — a plain number (SI) or a value with a unit, e.g.
/// `200 [N*m/rad]` or `-30 [deg]` — read by the language's own parser; with `want`, its
/// unit must be of that dimension (a plain number is taken in SI); `what` names what the
/// value is for in the message.
pub fn quantity(text: &str, want: Option<Dim>, what: &str) -> Result<f64, String> {
    let t = text.trim();
    if t.is_empty() || t.contains(['\n', '\r', '#', ';', '{', '}']) {
        return Err("expected a value such as `200 [N*m/rad]`, `0.5` or `-30 [deg]`".into());
    }
    // The language reads the value: a one-parameter model around it.
    let src = format!(
        "model value\nparam v = {t}\nlink a {{ length = 1 [m]; mass = 1 [kg] }}\n\
         actuator m {{ inertia = 1 [kg*m^2] }}\nchain = ground, m, a\n"
    );
    let loaded = flexdyn_dsl::load_str("value", &src).map_err(|e| {
        let msgs: Vec<String> = e
            .diagnostics
            .errors()
            .map(|d| match &d.help {
                Some(h) => format!("{} ({h})", d.message),
                None => d.message.clone(),
            })
            .collect();
        msgs.join("; ")
    })?;
    let v = &loaded.model.params[0];
    if v.deps.iter().len() > 0 {
        return Err("a value cannot name parameters".into());
    }
    if let (Some(d), Some(want)) = (v.dim, want)
        && d != want
    {
        return Err(format!("the unit is of {d}, but {what} is in {want}"));
    }
    if !v.value.is_finite() {
        return Err("the value is not finite".into());
    }
    Ok(v.value)
}

/// The static equilibrium of a chain with continuous links at `pose` (`crate::chain`): the
/// same Newton iteration as for lumped chains on K q + g(q) = B_c τ, A q = pose, from the
/// relaxed pose, with ∂g/∂q by central differences of the exact gradient g (step 1e-6: its
/// truncation error ~1e-12 relative, below the iteration's tolerance, and in the linearised
/// stiffness).
fn chain_equilibrium(
    model: &Model,
    pose: &Pose,
) -> Result<(NumericModel, OperatingPoint), Failure> {
    let chain = crate::chain::Chain::new(model)?;
    let n = chain.dof();
    let zero = vec![0.0; n];
    let relaxed = chain.relaxed(model, &|a| pose.angle(a));
    let at = |q: &[f64]| chain.at(model, q, &zero);
    let rest = at(&relaxed)?;
    let commanded = commanded(model, pose)?;
    let mut a = DMatrix::zeros(commanded.len(), n);
    for (r, (act, _)) in commanded.iter().enumerate() {
        if let Some(f) = &rest.angles[*act] {
            a.set_row(r, &f.transpose());
        }
    }
    let mut problem = Problem::new(pose, &commanded, rest.linear.k.clone(), &rest.linear.b, a);
    let gravity = |q: &[f64]| at(q).map(|s| s.gravity);
    let hessian = |q: &[f64]| -> Result<DMatrix<f64>, Failure> {
        let mut h = DMatrix::zeros(n, n);
        for j in 0..n {
            let step = 1e-6 * q[j].abs().max(1.0);
            let (mut up, mut down) = (q.to_vec(), q.to_vec());
            up[j] += step;
            down[j] -= step;
            let d = (gravity(&up)? - gravity(&down)?) / (2.0 * step);
            h.set_column(j, &d);
        }
        Ok(h)
    };
    // The largest generalised weight: every part horizontal.
    let horizontal = chain.relaxed(model, &|_| 0.0);
    problem.weight = gravity(&horizontal)?.amax();
    let mut x0 = DVector::zeros(n + commanded.len());
    x0.rows_mut(0, n)
        .copy_from(&DVector::from_column_slice(&relaxed));
    let (x, iterations, err) = problem.solve(x0, &gravity, &hessian)?;
    let q: Vec<f64> = x.rows(0, n).iter().copied().collect();
    let snap = at(&q)?;
    let mut nm = snap.linear;
    nm.k += hessian(&q)?;
    let holding = holding(model, &commanded, &x.rows(n, commanded.len()).clone_owned());
    let tip_displacement = (0..model.links.len())
        .filter_map(|l| {
            let (p, p0) = (snap.tips[l]?, rest.tips[l]?);
            Some((model.links[l].name.clone(), p[0] - p0[0], p[1] - p0[1]))
        })
        .collect();
    let op = OperatingPoint {
        pose: pose_names(model, pose, &commanded),
        outputs: snap.y.iter().copied().collect(),
        q,
        holding,
        tip_displacement,
        iterations,
        residual: err,
    };
    Ok((nm, op))
}
