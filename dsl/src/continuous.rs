//! Derive stage, continuous links: the linear equations of one flexible link pinned to a
//! rotor, discretised by polynomial Rayleigh–Ritz (`ritz(degree = D)`, `ritz(shapes = [...])`)
//! or cubic Hermite beam elements (`elements(N)`), symbolic in the parameters.
//!
//! # The model
//! A rotor (inertia Ir, viscous friction cr) turns the root of a uniform Euler–Bernoulli link
//! (length l, mass per length ρ, bending stiffness EI) that carries a payload (mass mc,
//! rotary inertia Jc) at its tip; planar, small deflections. With a gear n and no reducer
//! elasticity the rotor turns n times faster than the link, so Ir and cr enter as n²·Ir and
//! n²·cr and the motor torque T as the generalised force n·T on θ (as in [`crate::derive`]).
//! The transverse displacement is y(x, t) = x θ(t) + w(x, t): θ is the rigid rotation (the
//! coordinate `ACTUATOR.angle`), and w is the elastic deflection measured from the rotor's
//! frame, so w(0) = w'(0) = 0 and no shape carries the rigid rotation a second time (the
//! seed's chapter V did; see `reference-values.md`). With w = Σ φₖ(x) qₖ,
//!   T = ½ Ir θ̇² + ½ ∫₀ˡ ρ ẏ² dx + ½ mc ẏ(l)² + ½ Jc (θ̇ + ẇ'(l))²,   V = ½ ∫₀ˡ EI w''² dx,
//! so, with coordinates (θ, q₁ … qₙ),
//!   M_θθ = Ir + ρl³/3 + mc l² + Jc,
//!   M_θk = ∫ρ x φₖ + mc l φₖ(l) + Jc φₖ'(l),
//!   M_jk = ∫ρ φⱼ φₖ + mc φⱼ(l) φₖ(l) + Jc φⱼ'(l) φₖ'(l),
//!   K_jk = ∫EI φⱼ'' φₖ'',  K_θ· = 0,   D = cr on θ only,   B = n on θ.
//! Outputs: `ACTUATOR.angle` = θ, `LINK.tip.position` = l θ + Σ φₖ(l) qₖ,
//! `LINK.tip.slope` = θ + Σ φₖ'(l) qₖ, and their `.rate`s.
//!
//! `ritz(degree = D)` imposes the geometric conditions w(0) = w'(0) = 0 only: the tip's
//! natural conditions (EI w''(l) = −Jc ÿ'(l), EI w'''(l) = mc ÿ(l)) come out of the
//! energy, as Rayleigh–Ritz requires, so it converges with or without payload inertia.
//! `ritz(degree = D, moment_free_tip = true)` also imposes w''(l) = 0 (the seed's chapter V
//! basis): the natural condition of a tip without rotary inertia. With Jc > 0 the exact modes
//! have EI w''(l) ≠ 0, so that basis stays an upper bound but converges only algebraically
//! (first mode 1.4e-3 high at D = 20 with Jc = 0.5 kg·m², against 1e-15 for Jc = 0).
//!
//! Gravity (along −y) does not enter the linear matrices: V_g = g(∫ρ y + mc y(l)) is linear
//! in the coordinates at rest, so its Hessian vanishes; its gradient is reported as
//! [`Continuous::gravity_at_rest`] (rest is not an equilibrium under gravity).
//!
//! Modal damping is not a term of the Lagrangian: [`Continuous::modal_damping`] lists the
//! ratios for the runtime to add (`flexdyn_runtime::modal::modal_damping`).

pub mod poly;
mod shapes;
#[cfg(test)]
mod tests;

use crate::derive::Linear;
use crate::diag::{Diagnostic, Span};
use crate::lower::{Bindings, lower};
use crate::model::*;
use crate::sym::Expr;
use num_rational::BigRational;
use num_traits::Zero;
use std::collections::BTreeMap;

/// The linear model of a single continuous link, ready for numerical analysis.
#[derive(Clone, Debug)]
pub struct Continuous {
    /// The discretisation it was derived with.
    pub method: Discretization,
    /// `ACTUATOR.angle`, then the elastic coordinates: `LINK.q1 …` (ritz; metres, the
    /// amplitude of basis function k) or `LINK.w1, LINK.s1, …` (elements: deflection in m and
    /// slope in rad of node i, node N at the tip).
    pub coords: Vec<String>,
    /// Input names, in the order of the columns of `linear.input`.
    pub inputs: Vec<String>,
    /// Output names, in the order of the rows of `linear.cq` and `linear.cv`.
    pub output_names: Vec<String>,
    /// M, D (rotor viscous friction only), K, B, Cq, Cv, symbolic in the parameters.
    pub linear: Linear,
    /// Damping ratio of each flexible mode, lowest frequency first (one per elastic
    /// coordinate): `modal_damping` of the link, its last value repeated, 0 when absent.
    pub modal_damping: Vec<f64>,
    /// ∂V_g/∂q at rest (zero without gravity).
    pub gravity_at_rest: Vec<Expr>,
    /// Set when some shape integrals were computed by quadrature (non-polynomial
    /// `ritz(shapes = ...)`): those entries are numbers, not expressions.
    pub quadrature: Option<Quadrature>,
}

/// How the integrals of non-polynomial shape functions were computed, and how well.
#[derive(Clone, Debug, PartialEq)]
pub struct Quadrature {
    /// Gauss–Legendre points per panel.
    pub points: usize,
    /// Equal panels over [0, l] of the accepted rule.
    pub panels: usize,
    /// max over the integrals of |I(P) − I(P/2)| / scale, where scale is the Cauchy–Schwarz
    /// bound of the integral (e.g. √(∫φⱼ² ∫φₖ²) for ∫φⱼφₖ): an a-posteriori estimate of the
    /// relative error of the coarser rule, so a conservative one for the accepted finer rule
    /// on smooth shapes (see `shapes` for what is guaranteed).
    pub error_estimate: f64,
    /// Parameters whose file values are baked into the numeric entries (those the shapes
    /// and the link length read, and those they are computed from), ascending: varying them
    /// (a sweep) does not change those entries.
    /// ρ, EI, mc, Jc, Ir, cr and the gear stay symbolic.
    pub frozen: Vec<usize>,
}

/// The items of a chain `ground, ACTUATOR, LINK[, PAYLOAD]`, as indices into the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SingleLink {
    /// Index into `Model::actuators` of the driving actuator.
    pub actuator: usize,
    /// Index into `Model::links` of the flexible link.
    pub link: usize,
    /// Index into `Model::payloads` of the tip payload, if there is one.
    pub payload: Option<usize>,
}

/// The signals a single continuous link can output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BeamSignal {
    /// θ, the rotor (and link root) angle, output side.
    RotorAngle,
    /// y(l) = l θ + w(l).
    TipPosition,
    /// y'(l) = θ + w'(l).
    TipSlope,
}

/// The numbers of a single-link model at the file's values (SI), for the numerical methods
/// (`modes(N)`, the exact solution) that do not go through the symbolic assembly.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamValues {
    /// The actuator's name.
    pub actuator: String,
    /// The link's name.
    pub link: String,
    /// Rotor inertia seen by θ: n²·Ir (kg·m²).
    pub ir: f64,
    /// Rotor viscous friction seen by θ: n²·cr (N·m·s/rad).
    pub cr: f64,
    /// Mass per unit length (kg/m).
    pub rho: f64,
    /// Link length l (m).
    pub length: f64,
    /// Bending stiffness EI (N·m²).
    pub ei: f64,
    /// Payload mass (kg), 0 without a payload.
    pub mc: f64,
    /// Payload rotary inertia (kg·m²), 0 when not given.
    pub jc: f64,
    /// Gear ratio n: the generalised force on θ per unit motor torque.
    pub gear: f64,
    /// Every output of the model, with its `.rate` flag, in order.
    pub outputs: Vec<(BeamSignal, bool)>,
    /// The link's `modal_damping` values as written (not expanded).
    pub modal_damping: Vec<f64>,
}

fn method_name(d: &Discretization) -> &'static str {
    match d {
        Discretization::Rigid => "a rigid link",
        Discretization::Lumped { .. } => "lumped",
        Discretization::Modes(_) => "modes",
        Discretization::RitzDegree { .. } | Discretization::RitzShapes(_) => "ritz",
        Discretization::Elements(_) => "elements",
    }
}

fn item_span(model: &Model, item: ChainItem) -> Span {
    match item {
        ChainItem::Actuator(a) => model.actuators[a].span,
        ChainItem::Link(l) => model.links[l].span,
        ChainItem::Payload(p) => model.payloads[p].span,
    }
}

/// Recognise `ground, ACTUATOR, LINK[, PAYLOAD]` with a continuously discretised link and an
/// actuator without internal elasticity; anything else is a located error.
pub fn single_link(model: &Model) -> Result<SingleLink, Diagnostic> {
    let (first_link, method) = model
        .chain
        .iter()
        .find_map(|c| match c {
            ChainItem::Link(l) => Some((*l, &model.links[*l].method)),
            _ => None,
        })
        .map_or((None, "modes/ritz/elements"), |(l, m)| {
            (Some(l), method_name(m))
        });
    let shape_error = |span: Span, label: &str| {
        Diagnostic::error(
            span,
            format!(
                "{method} needs a single-link chain: `chain = ground, ACTUATOR, LINK` or \
                 `ground, ACTUATOR, LINK, PAYLOAD`"
            ),
            label.to_string(),
        )
        .with_help("discretise multi-link chains with `lumped(joints = N)` or `rigid` links")
    };
    let fallback = first_link.map_or(Span::new(0, 0), |l| model.links[l].span);
    let sl = match model.chain.as_slice() {
        [ChainItem::Actuator(a), ChainItem::Link(l)] => SingleLink {
            actuator: *a,
            link: *l,
            payload: None,
        },
        [
            ChainItem::Actuator(a),
            ChainItem::Link(l),
            ChainItem::Payload(p),
        ] => SingleLink {
            actuator: *a,
            link: *l,
            payload: Some(*p),
        },
        [
            ChainItem::Actuator(_),
            ChainItem::Link(_),
            ChainItem::Payload(_),
            extra,
            ..,
        ]
        | [ChainItem::Actuator(_), ChainItem::Link(_), extra, ..] => {
            return Err(shape_error(
                item_span(model, *extra),
                "the chain goes on past the first link and its payload",
            ));
        }
        [] => return Err(shape_error(fallback, "the chain is empty")),
        [first, ..] => {
            return Err(shape_error(
                item_span(model, *first),
                "expected an actuator, then the link",
            ));
        }
    };
    let link = &model.links[sl.link];
    if matches!(
        link.method,
        Discretization::Rigid | Discretization::Lumped { .. }
    ) {
        return Err(Diagnostic::error(
            link.span,
            format!(
                "link `{}` is {}: the continuous derivation handles modes, ritz and elements",
                link.name,
                if link.method == Discretization::Rigid {
                    "rigid".to_string()
                } else {
                    format!("discretised by {}", link.method.label())
                }
            ),
            "not a continuous discretisation",
        ));
    }
    let act = &model.actuators[sl.actuator];
    if let Some(k) = &act.stiffness {
        return Err(Diagnostic::error(
            k.span,
            format!(
                "actuator `{}` has internal elasticity (`stiffness`), which {} links do not \
                 support yet",
                act.name,
                method_name(&link.method)
            ),
            "reducer elasticity",
        )
        .with_help("remove `stiffness` (a rigid reducer), or use `lumped(joints = N)`"));
    }
    if link.ei.is_none() {
        return Err(Diagnostic::error(
            link.span,
            format!("link `{}` has no `EI`", link.name),
            "a flexible link needs its bending stiffness",
        ));
    }
    Ok(sl)
}

/// Each output as a signal of the single link, or a located error for outputs these methods
/// do not have (joint deflections, reducer torque).
fn beam_outputs(model: &Model, sl: SingleLink) -> Result<Vec<(BeamSignal, bool)>, Diagnostic> {
    let method = method_name(&model.links[sl.link].method);
    model
        .outputs
        .iter()
        .map(|o| {
            let s = match o.signal {
                Signal::ActuatorAngle(a) if a == sl.actuator => Some(BeamSignal::RotorAngle),
                Signal::TipPosition(l) if l == sl.link => Some(BeamSignal::TipPosition),
                Signal::TipSlope(l) if l == sl.link => Some(BeamSignal::TipSlope),
                _ => None,
            };
            s.map(|s| (s, o.rate)).ok_or_else(|| {
                Diagnostic::error(
                    o.span,
                    format!(
                        "output `{}` (`{}`) is not available for {method}",
                        o.name, o.path
                    ),
                    "not available for modes/ritz/elements",
                )
                .with_help(
                    "these methods give ACTUATOR.angle, LINK.tip.position and LINK.tip.slope \
                     (and their .rate)",
                )
            })
        })
        .collect()
}

/// The single-link model's numbers at the file's values; for `modes(N)` and the exact
/// solution. Accepts every continuous discretisation.
pub fn beam_values(model: &Model) -> Result<BeamValues, Diagnostic> {
    let sl = single_link(model)?;
    let link = &model.links[sl.link];
    let act = &model.actuators[sl.actuator];
    let n = act.gear_ratio();
    let l = link.length.value;
    let payload = sl.payload.map(|p| &model.payloads[p]);
    Ok(BeamValues {
        actuator: act.name.clone(),
        link: link.name.clone(),
        ir: act.inertia.value * n * n,
        cr: act.viscous.as_ref().map_or(0.0, |q| q.value) * n * n,
        rho: link.total_mass() / l,
        length: l,
        ei: link.ei.as_ref().map_or(0.0, |q| q.value),
        mc: payload.map_or(0.0, |p| p.mass.value),
        jc: payload
            .and_then(|p| p.inertia.as_ref())
            .map_or(0.0, |q| q.value),
        gear: n,
        outputs: beam_outputs(model, sl)?,
        modal_damping: link.modal_damping.iter().map(|q| q.value).collect(),
    })
}

/// One ratio per flexible mode: the values given, the last one repeated; none → 0.
pub fn expand_ratios(given: &[f64], flexible: usize) -> Vec<f64> {
    (0..flexible)
        .map(|k| given.get(k).or(given.last()).copied().unwrap_or(0.0))
        .collect()
}

/// The physical parameters as expressions.
#[derive(Clone, Debug)]
pub(crate) struct Sym {
    pub l: Expr,
    pub rho: Expr,
    pub ei: Expr,
    pub ir: Expr,
    pub cr: Expr,
    pub mc: Expr,
    pub jc: Expr,
    pub gear: Expr,
    pub g: Expr,
}

pub(crate) fn symbols(model: &Model, sl: SingleLink) -> Result<Sym, Diagnostic> {
    let lo = |q: &Quantity| lower(model, &q.expr, &Bindings::default());
    let opt = |q: Option<&Quantity>| q.map(lo).transpose().map(Option::unwrap_or_default);
    let link = &model.links[sl.link];
    let act = &model.actuators[sl.actuator];
    let payload = sl.payload.map(|p| &model.payloads[p]);
    let l = lo(&link.length)?;
    let rho = match &link.mass {
        MassSpec::PerLength(q) => lo(q)?,
        MassSpec::Total(q) => lo(q)? / &l,
    };
    let gear = act
        .gear
        .as_ref()
        .map(lo)
        .transpose()?
        .unwrap_or_else(Expr::one);
    let n2 = gear.powi(2);
    Ok(Sym {
        ei: opt(link.ei.as_ref())?,
        ir: lo(&act.inertia)? * &n2,
        cr: opt(act.viscous.as_ref())? * &n2,
        mc: opt(payload.map(|p| &p.mass))?,
        jc: opt(payload.and_then(|p| p.inertia.as_ref()))?,
        g: opt(model.gravity.as_ref())?,
        rho,
        l,
        gear,
    })
}

/// What a family of elastic shape functions contributes, every entry with its physical factor
/// (ρ, EI) included; the payload and the rotor are added by [`assemble`].
#[derive(Clone, Debug, Default)]
pub(crate) struct Elastic {
    /// ∫ρ x φₖ dx.
    pub coupling: Vec<Expr>,
    /// ∫ρ φⱼ φₖ dx.
    pub mass: Vec<Vec<Expr>>,
    /// ∫EI φⱼ'' φₖ'' dx.
    pub stiffness: Vec<Vec<Expr>>,
    /// ∫ρ φₖ dx (gravity).
    pub area: Vec<Expr>,
    /// φₖ(l).
    pub tip: Vec<Expr>,
    /// φₖ'(l).
    pub tip_slope: Vec<Expr>,
}

fn q(r: &BigRational) -> Expr {
    if r.is_zero() {
        Expr::zero()
    } else {
        Expr::from(r.clone())
    }
}

/// `ritz(degree = D[, moment_free_tip])`: w(x) = Σ qₙ φₙ(x/l) over the basis of
/// [`poly::ritz_basis`].
///
/// Formula (ξ = x/l, everything exact): ∫ρxφ = ρl²∫ξφ dξ, ∫ρφφ = ρl∫φφ dξ,
/// ∫EIφ''φ'' = (EI/l³)∫φ_ξξ φ_ξξ dξ, φ'(l) = φ_ξ(1)/l.
fn ritz_degree(degree: usize, moment_free_tip: bool, s: &Sym) -> Elastic {
    let basis = poly::ritz_basis(degree, moment_free_tip);
    let scaled: Vec<poly::Scaled> = basis.iter().map(poly::Scaled::new).collect();
    let d2: Vec<poly::Scaled> = basis
        .iter()
        .map(|p| poly::Scaled::new(&p.derivative().derivative()))
        .collect();
    let one = poly::Scaled::new(&poly::Poly::from_ints(&[1]));
    let rho_l = &s.rho * &s.l;
    let rho_l2 = &rho_l * &s.l;
    let ei_l3 = &s.ei / s.l.powi(3);
    let n = basis.len();
    let mut e = Elastic::default();
    for (j, pj) in basis.iter().enumerate() {
        e.coupling.push(&rho_l2 * q(&scaled[j].inner(&one, 1)));
        e.area.push(&rho_l * q(&pj.integral()));
        e.tip.push(q(&pj.at_one()));
        e.tip_slope.push(q(&pj.derivative().at_one()) / &s.l);
        e.mass.push(
            (0..n)
                .map(|k| &rho_l * q(&scaled[j].inner(&scaled[k], 0)))
                .collect(),
        );
        e.stiffness.push(
            (0..n)
                .map(|k| &ei_l3 * q(&d2[j].inner(&d2[k], 0)))
                .collect(),
        );
    }
    e
}

/// The consistent mass and stiffness matrices of one cubic Hermite element of length h, in the
/// local order (w₁, s₁, w₂, s₂), as the assembly builds them (from exact integrals of the
/// Hermite functions): ρh/420·[156, 22h, 54, −13h; …] and EI/h³·[12, 6h, −12, 6h; …].
pub fn element_matrices(rho: &Expr, ei: &Expr, h: &Expr) -> ([[Expr; 4]; 4], [[Expr; 4]; 4]) {
    let hi = poly::hermite_integrals();
    let sigma = |a: usize| (a % 2) as i64;
    let m = std::array::from_fn(|a| {
        std::array::from_fn(|b| rho * h.powi(1 + sigma(a) + sigma(b)) * q(&hi.mass[a][b]))
    });
    let k = std::array::from_fn(|a| {
        std::array::from_fn(|b| ei * h.powi(sigma(a) + sigma(b) - 3) * q(&hi.stiffness[a][b]))
    });
    (m, k)
}

/// `elements(N)`: N equal cubic Hermite elements, node 0 clamped to the rotor frame.
///
/// Formula: on element e (nodes e−1, e; x = (e−1+ξ)h, h = l/N) the local functions are
/// H₁, hH₂, H₃, hH₄ ([`poly::hermite`]); with σ = 0 for a deflection and 1 for a slope,
/// mass ρh^{1+σₐ+σ_b}∫HₐH_b, stiffness EIh^{σₐ+σ_b−3}∫Hₐ''H_b'', coupling
/// ∫ρxφₐ = ρh^{2+σₐ}((e−1)∫Hₐ + ∫ξHₐ). The power of h depends only on the kinds of the two
/// global coordinates, so the exact rational sums are assembled first and multiplied by the
/// symbolic factor once.
fn elements(n: usize, s: &Sym) -> Elastic {
    let hi = poly::hermite_integrals();
    let dofs = 2 * n;
    // Banded sums (|i − j| ≤ 3): a dense rational matrix of 4000² entries would not fit.
    let mut mass: BTreeMap<(usize, usize), BigRational> = BTreeMap::new();
    let mut stiff: BTreeMap<(usize, usize), BigRational> = BTreeMap::new();
    let mut coupling = vec![BigRational::zero(); dofs];
    let mut area = vec![BigRational::zero(); dofs];
    for e in 1..=n {
        // Global coordinate of local dof a: node e−1 for a < 2, node e otherwise; node 0 is
        // clamped (w = w' = 0) and has none.
        let global = |a: usize| {
            let node = if a < 2 { e - 1 } else { e };
            (node > 0).then(|| 2 * (node - 1) + a % 2)
        };
        let offset = BigRational::from_integer((e as i64 - 1).into());
        for a in 0..4 {
            let Some(ga) = global(a) else { continue };
            coupling[ga] += &offset * &hi.area[a] + &hi.first_moment[a];
            area[ga] += &hi.area[a];
            for b in 0..4 {
                let Some(gb) = global(b) else { continue };
                *mass.entry((ga, gb)).or_default() += &hi.mass[a][b];
                *stiff.entry((ga, gb)).or_default() += &hi.stiffness[a][b];
            }
        }
    }
    let h = &s.l * Expr::rational(1, n as i64);
    let hp = |k: i64| h.powi(k);
    let sigma = |g: usize| (g % 2) as i64;
    let mut el = Elastic::default();
    for g in 0..dofs {
        el.coupling
            .push(&s.rho * hp(2 + sigma(g)) * q(&coupling[g]));
        el.area.push(&s.rho * hp(1 + sigma(g)) * q(&area[g]));
        // Node N is the tip: w_N is y(l) − lθ, s_N is y'(l) − θ.
        let at_tip = g + 2 >= dofs;
        el.tip.push(if at_tip && g % 2 == 0 {
            Expr::one()
        } else {
            Expr::zero()
        });
        el.tip_slope.push(if at_tip && g % 2 == 1 {
            Expr::one()
        } else {
            Expr::zero()
        });
    }
    el.mass = vec![vec![Expr::zero(); dofs]; dofs];
    el.stiffness = vec![vec![Expr::zero(); dofs]; dofs];
    for ((i, j), r) in &mass {
        el.mass[*i][*j] = &s.rho * hp(1 + sigma(*i) + sigma(*j)) * q(r);
    }
    for ((i, j), r) in &stiff {
        el.stiffness[*i][*j] = &s.ei * hp(sigma(*i) + sigma(*j) - 3) * q(r);
    }
    el
}

/// Rotor, rigid rotation and payload around the elastic part: the formulas of the module docs.
fn assemble(
    model: &Model,
    sl: SingleLink,
    s: &Sym,
    el: Elastic,
    quadrature: Option<Quadrature>,
) -> Result<Continuous, Diagnostic> {
    let outputs = beam_outputs(model, sl)?;
    let link = &model.links[sl.link];
    let act = &model.actuators[sl.actuator];
    // The coordinates' names by the rule every chain shares (`Discretization::elastic_names`).
    let names = link.method.elastic_names(&link.name);
    let ne = el.tip.len();
    if names.len() != ne {
        return Err(Diagnostic::error(
            link.span,
            format!(
                "internal error: {} shape functions and {} coordinate names",
                ne,
                names.len()
            ),
            "while assembling this link",
        ));
    }
    let n = ne + 1;
    let zeros = |r: usize, c: usize| vec![vec![Expr::zero(); c]; r];
    let (l, mc, jc) = (&s.l, &s.mc, &s.jc);
    // Row and column 0 are θ; the elastic blocks are moved in, not copied (elements(N) has
    // (2N)² entries).
    let m0: Vec<Expr> = (0..ne)
        .map(|j| &el.coupling[j] + mc * l * &el.tip[j] + jc * &el.tip_slope[j])
        .collect();
    let mut mass: Vec<Vec<Expr>> = Vec::with_capacity(n);
    mass.push(
        std::iter::once(&s.ir + &s.rho * l.powi(3) * Expr::rational(1, 3) + mc * l.powi(2) + jc)
            .chain(m0.iter().cloned())
            .collect(),
    );
    for (j, row) in el.mass.into_iter().enumerate() {
        mass.push(std::iter::once(m0[j].clone()).chain(row).collect());
    }
    // The payload: mc φⱼ(l)φₖ(l) + Jc φⱼ'(l)φₖ'(l), only where the tip values are not zero.
    let nonzero = |v: &[Expr]| -> Vec<usize> { (0..ne).filter(|&k| !v[k].is_zero()).collect() };
    for (c, v) in [(mc, &el.tip), (jc, &el.tip_slope)] {
        if c.is_zero() {
            continue;
        }
        let nz = nonzero(v);
        for &j in &nz {
            for &k in &nz {
                mass[j + 1][k + 1] = &mass[j + 1][k + 1] + c * &v[j] * &v[k];
            }
        }
    }
    let mut stiffness: Vec<Vec<Expr>> = Vec::with_capacity(n);
    stiffness.push(vec![Expr::zero(); n]);
    for row in el.stiffness {
        stiffness.push(std::iter::once(Expr::zero()).chain(row).collect());
    }
    let mut damping = zeros(n, n);
    damping[0][0] = s.cr.clone();
    let mut input = zeros(n, model.inputs.len());
    for (col, inp) in model.inputs.iter().enumerate() {
        if inp.actuator == sl.actuator {
            input[0][col] = s.gear.clone();
        }
    }
    let mut cq = Vec::new();
    let mut cv = Vec::new();
    for (sig, rate) in &outputs {
        let row: Vec<Expr> = match sig {
            BeamSignal::RotorAngle => {
                let mut r = vec![Expr::zero(); n];
                r[0] = Expr::one();
                r
            }
            BeamSignal::TipPosition => std::iter::once(l.clone())
                .chain(el.tip.iter().cloned())
                .collect(),
            BeamSignal::TipSlope => std::iter::once(Expr::one())
                .chain(el.tip_slope.iter().cloned())
                .collect(),
        };
        let zero = vec![Expr::zero(); n];
        if *rate {
            cq.push(zero);
            cv.push(row);
        } else {
            cq.push(row);
            cv.push(zero);
        }
    }
    let gravity_at_rest = if s.g.is_zero() {
        vec![Expr::zero(); n]
    } else {
        std::iter::once(&s.g * (&s.rho * l.powi(2) * Expr::rational(1, 2) + mc * l))
            .chain((0..ne).map(|k| &s.g * (&el.area[k] + mc * &el.tip[k])))
            .collect()
    };
    let given: Vec<f64> = link.modal_damping.iter().map(|q| q.value).collect();
    Ok(Continuous {
        method: link.method.clone(),
        coords: std::iter::once(format!("{}.angle", act.name))
            .chain(names)
            .collect(),
        inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
        output_names: model.outputs.iter().map(|o| o.name.clone()).collect(),
        linear: Linear {
            mass,
            damping,
            stiffness,
            input,
            cq,
            cv,
        },
        modal_damping: expand_ratios(&given, ne),
        gravity_at_rest,
        quadrature,
    })
}

/// Derive the linear model of a single-link chain whose link is discretised by
/// `ritz(degree = D)`, `ritz(shapes = [...])` or `elements(N)`.
///
/// `modes(N)` needs the exact eigenfunctions, which are numerical: it is assembled by the
/// runtime (`flexdyn_runtime::modal::assumed_modes`, from [`beam_values`]).
pub fn linear_continuous(model: &Model) -> Result<Continuous, Diagnostic> {
    let sl = single_link(model)?;
    let link = &model.links[sl.link];
    let s = symbols(model, sl)?;
    let (el, quadrature) = match &link.method {
        Discretization::RitzDegree {
            degree,
            moment_free_tip,
        } => (ritz_degree(*degree, *moment_free_tip, &s), None),
        Discretization::Elements(n) => (elements(*n, &s), None),
        Discretization::RitzShapes(shapes) => shapes::shapes(model, link, shapes, &s)?,
        Discretization::Modes(_) => {
            return Err(Diagnostic::error(
                link.span,
                format!(
                    "link `{}` uses modes(N), whose shapes are numerical: it has no symbolic \
                     assembly",
                    link.name
                ),
                "assumed modes",
            )
            .with_help("assemble it with flexdyn_runtime::modal::assumed_modes(beam_values(..))"));
        }
        // single_link refused these.
        Discretization::Rigid | Discretization::Lumped { .. } => {
            return Err(Diagnostic::error(
                link.span,
                "not a continuous link",
                "internal: refused earlier",
            ));
        }
    };
    assemble(model, sl, &s, el, quadrature)
}
