//! Derive stage, multi-link chains with continuous links: the chain's kinetic energy from
//! each body's mass invariants in its floating frame, evaluated numerically at a pose, and
//! the linear model about it.
//!
//! **Bodies and coordinates.** In chain order: an actuator with internal elasticity adds its
//! rotor angle (relative to its stator, motor side); a rigid link adds its absolute angle;
//! a lumped link the absolute angle of each rigid part; a continuous link (`modes`, `ritz`,
//! `elements`) the absolute angle θ of its root tangent and its elastic coordinates η. A
//! continuous link is a floating frame: its points sit at r + R(θ)[x; w(x)] with
//! w = Σ φₖ ηₖ measured from the root tangent (w(0) = w'(0) = 0), small deflections; link
//! i+1's root is at link i's tip, r + R(θ)[l + u(l); w(l)] (u: foreshortening, below), and its root tangent is the tip slope
//! θ + w'(l) plus the joint angle (the chain conventions of the language).
//!
//! **Foreshortening.** A bent inextensible link's points are drawn back along its axis:
//! u(x) = −½∫₀ˣ w'² dξ = −½ ηᵀH(x)η with H(x) = ∫₀ˣ φ'φ'ᵀ dξ, so they sit at
//! r + R(θ)[x + u(x); w(x)] and the tip at r + R(θ)[l − ½ηᵀH(l)η; w(l)]. It is second order
//! in η in the positions but first order in the equations of motion, like the frame's
//! centrifugal softening: the axial loads (centrifugal, the root's acceleration, gravity, what
//! the link carries) times it give the geometric stiffness — the centrifugal stiffening of a
//! spinning link, the softening of a compressed one. Kept as the consistent first-order
//! floating-frame model keeps it: the link's own kinetic energy to second order in η (below),
//! the outboard bodies at the foreshortened tip exactly (their positions, Jacobians and bias
//! accelerations carry u(l)), gravity's potential with it. M(q) and h(q, q̇) stay those of a
//! Lagrangian (energy is conserved, h is the Christoffel form of M), and at rest (η = 0,
//! q̇ = 0) the terms vanish, so the linear model about a pose without gravity is unchanged;
//! under gravity the equilibrium's stiffness ∂g/∂q (by differences of the exact gradient)
//! includes the weights' geometric stiffness. Needs the shapes' slopes: `elements` (Hermite
//! slopes, exact by 4 Gauss points an element), `ritz(degree = D)` (exact in the rationals),
//! `modes(N)` (the eigenfunctions' slopes by Gauss–Legendre); for `ritz(shapes = [...])` the
//! term is omitted (its shapes are expressions without slopes here). Against Exudyn's
//! geometrically exact cables on issue 15's two-link swing (`tests/chain.rs`) this takes
//! elements(8) from 2.2e-3 / 5.0e-3 rad to 5.1e-5 / 2.7e-4 rad.
//!
//! **Kinetic energy.** With the body's generalised velocity ν = (ṙ, θ̇, η̇) = G(q) q̇,
//! T = ½ νᵀ 𝕄 ν, where, with S the rotation by +90° and the invariants m = ∫ρ, S_x = ∫ρx,
//! I_xx = ∫ρx², Sₖ = ∫ρφₖ, S_xk = ∫ρxφₖ, M_ee = ∫ρφφᵀ of the link's own shapes and the
//! foreshortening's C = ∫ρH(x) dx, D = ∫ρxH(x) dx, with a = ∫ρ p = (S_x − ½ηᵀCη, Sᵀη) and
//! a_η = ∂a/∂η = [−(Cη)ᵀ; Sᵀ]:
//!   𝕄_rr = m I,  𝕄_rθ = R S a,  𝕄_rη = R a_η,
//!   𝕄_θθ = I_xx + ηᵀ(M_ee − D)η,  𝕄_θη = S_xkᵀ,  𝕄_ηη = M_ee,
//! the body's quadratic velocity terms −θ̇² R a + 2θ̇ R S a_η η̇ − R (η̇ᵀCη̇, 0) on r,
//! 2θ̇ ηᵀ(M_ee − D)η̇ on θ and −θ̇²(M_ee − D)η on η (Lagrange's equations of this T).
//! (From |ṙ + θ̇ R S p + R ṗ|², p = [x + u; w], integrated over the link and kept to second
//! order in η: the dropped terms, ∫ρu², ∫ρ|u̇|², ∫ρ(u ẇ − w u̇), are of third and fourth.) For `ritz` and `elements`
//! the invariants come from the single-link assembly of `flexdyn_dsl::continuous` (the same
//! exact integrals), so a one-link chain reproduces it. M(q) = Σ Gᵀ𝕄G + the rigid parts, point masses, payload and
//! rotor inertias as in `flexdyn_dsl::derive`. K and D: each continuous link's K_ee and its
//! modal damping (on the link's own modes, clamped at the root), the lumped joints' springs
//! and dampers, the reducers' springs and the rotors' viscous friction.
//!
//! **`modes(N)` in a chain.** A single link's `modes(N)` uses the hub–beam–payload
//! eigenfunctions, whose hub slope is not zero: they are not shapes of a floating frame
//! (w(0) = w'(0) = 0), and a link inside a chain has no hub of its own. Here a `modes(N)` link
//! uses the first N eigenfunctions of the link **clamped at its root** (in its floating
//! frame) **and carrying at its tip, as one body, the mass and the rotary inertia about the
//! tip of everything outboard** — actuator housings and rotors, links as uniform rods,
//! payloads — with the chain straight at its nominal pose (joint angles 0, no deflection):
//! `flexdyn_runtime::exact::ExactBeam::clamped_modes`. Why: the rigid motion of the link is
//! its own coordinate θ, so the shapes only need to span the deflection from the root
//! tangent, which is what clamped shapes do; and a tip body gives them the natural boundary
//! conditions (shear and moment from what the link carries) that the bare clamped–free
//! shapes, with their shear- and moment-free tip, miss. Any such basis is complete, so the
//! chain converges with N whatever the pose; the tip body sets how fast. On the two-link arm
//! of `tests/chain.rs` at a pose, the third frequency is within 8.9e-5 at N = 4 and 3e-7 at
//! N = 8 (2.7e-3 at N = 4 with the bare clamped–free shapes). The tip body's first moment
//! (outboard centre of mass off the tip) has no place in these eigenfunctions and is left
//! out of the basis (not of the dynamics: the chain assembles the outboard bodies as they
//! are). Its shapes are normalised to I_c = ρl³/3 + m_o l² + J_o, so K_ee = diag(I_c ωₖ²),
//! and Sₖ, S_xk, M_ee = ∫ρφφᵀ are integrated by Gauss–Legendre.

use crate::pipeline::{Failure, NumericModel, eval_matrix};
use flexdyn_dsl::continuous;
use flexdyn_dsl::model::{ChainItem, Discretization, Model, Signal, StiffnessRule};
use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

/// Whether a model needs this stage: a chain of more than one link with a continuous one.
pub fn applies(model: &Model) -> bool {
    model.is_continuous_chain()
}

fn is_continuous(l: &flexdyn_dsl::model::Link) -> bool {
    l.method.is_continuous()
}

/// A continuous link's invariants (see the module docs), at the file's values.
#[derive(Clone, Debug)]
struct Flexible {
    m: f64,
    sx: f64,
    ixx: f64,
    s: DVector<f64>,
    sxk: DVector<f64>,
    mee: DMatrix<f64>,
    kee: DMatrix<f64>,
    dee: DMatrix<f64>,
    /// φₖ(l) and φₖ'(l).
    tip_w: DVector<f64>,
    tip_s: DVector<f64>,
    /// The foreshortening integrals (module docs): C = ∫ρH, D = ∫ρxH and H(l), with
    /// H(x) = ∫₀ˣ φ'φ'ᵀ dξ.
    axial: Axial,
    /// C, M_ee − D and H(l) by their diagonals, for the products with η and η̇.
    by_diagonals: [Diagonals; 3],
    l: f64,
}

/// Writes the shapes' slopes φₖ'(x) at x into its slice.
type Slopes<'a> = dyn FnMut(f64, &mut [f64]) -> Result<(), Failure> + 'a;

/// A link's foreshortening u(x) = −½ ηᵀH(x)η, H(x) = ∫₀ˣ φ'φ'ᵀ dξ, through the integrals the
/// equations need: C = ∫₀ˡ ρ H(x) dx = ∫₀ˡ ρ(l − ξ) φ'φ'ᵀ dξ, D = ∫₀ˡ ρ x H(x) dx =
/// ∫₀ˡ ρ(l² − ξ²)/2 φ'φ'ᵀ dξ and H(l) = ∫₀ˡ φ'φ'ᵀ dξ.
#[derive(Clone, Debug)]
struct Axial {
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    hl: DMatrix<f64>,
}

impl Axial {
    fn zeros(e: usize) -> Axial {
        Axial {
            c: DMatrix::zeros(e, e),
            d: DMatrix::zeros(e, e),
            hl: DMatrix::zeros(e, e),
        }
    }

    /// By a composite Gauss–Legendre rule: `points` points on each of `panels` equal panels
    /// of [0, l], `slopes(x, out)` writing φₖ'(x).
    fn quadrature(
        l: f64,
        rho: f64,
        e: usize,
        panels: usize,
        points: usize,
        slopes: &mut Slopes<'_>,
    ) -> Result<Axial, Failure> {
        let gl = flexdyn_runtime::exact::GaussLegendre::new(points)
            .map_err(|err| Failure::Numeric(err.to_string()))?;
        let mut a = Axial::zeros(e);
        let h = l / panels as f64;
        let mut d1 = vec![0.0; e];
        for p in 0..panels {
            for (x, w) in gl.nodes.iter().zip(&gl.weights) {
                let xi = h * (p as f64 + 0.5 + 0.5 * x);
                let w = 0.5 * h * w;
                slopes(xi, &mut d1)?;
                let (wc, wd) = (w * rho * (l - xi), w * rho * 0.5 * (l * l - xi * xi));
                for j in 0..e {
                    for k in 0..e {
                        let pp = d1[j] * d1[k];
                        a.hl[(j, k)] += w * pp;
                        a.c[(j, k)] += wc * pp;
                        a.d[(j, k)] += wd * pp;
                    }
                }
            }
        }
        Ok(a)
    }

    /// `ritz(degree = D[, moment_free_tip])`: exact in the rationals, φ(x) = P(x/l):
    /// H(l) = (1/l)∫₀¹P'P'ᵀ, C = ρ∫₀¹(1 − ξ)P'P'ᵀ, D = ρl∫₀¹(1 − ξ²)/2 P'P'ᵀ.
    fn ritz(l: f64, rho: f64, degree: usize, moment_free_tip: bool) -> Axial {
        use flexdyn_dsl::continuous::poly::{Poly, ritz_basis};
        let d1: Vec<Poly> = ritz_basis(degree, moment_free_tip)
            .iter()
            .map(Poly::derivative)
            .collect();
        let e = d1.len();
        let number = |p: &Poly| {
            flexdyn_dsl::sym::Expr::from(p.integral()).eval(&flexdyn_dsl::sym::Env {
                params: &[],
                q: &[],
                qd: &[],
                t: 0.0,
            })
        };
        let (down, parabola) = (Poly::from_ints(&[1, -1]), Poly::from_ints(&[1, 0, -1]));
        let mut a = Axial::zeros(e);
        for j in 0..e {
            for k in j..e {
                let pp = d1[j].mul(&d1[k]);
                let (hl, c, d) = (
                    number(&pp) / l,
                    rho * number(&down.mul(&pp)),
                    0.5 * rho * l * number(&parabola.mul(&pp)),
                );
                for (m, v) in [(&mut a.hl, hl), (&mut a.c, c), (&mut a.d, d)] {
                    m[(j, k)] = v;
                    m[(k, j)] = v;
                }
            }
        }
        a
    }

    /// `elements(N)`: the Hermite slopes on each element (nodes i−1, i; local ξ, h = l/N):
    /// w-dofs H₁'/h, H₃'/h, s-dofs H₂', H₄'; 4 Gauss points per element integrate the
    /// degree-6 products exactly.
    fn elements(l: f64, rho: f64, n: usize) -> Result<Axial, Failure> {
        let h = l / n as f64;
        Axial::quadrature(l, rho, 2 * n, n, 4, &mut |x, out| {
            out.fill(0.0);
            let el = ((x / h).floor() as usize).min(n - 1);
            let xi = x / h - el as f64;
            let d = [
                (-6.0 * xi + 6.0 * xi * xi) / h,
                1.0 - 4.0 * xi + 3.0 * xi * xi,
                (6.0 * xi - 6.0 * xi * xi) / h,
                -2.0 * xi + 3.0 * xi * xi,
            ];
            for (a, v) in d.iter().enumerate() {
                let node = if a < 2 { el } else { el + 1 };
                if node > 0 {
                    out[2 * (node - 1) + a % 2] = *v;
                }
            }
            Ok(())
        })
    }
}

/// The invariants of link `li` driven by actuator `a`, from a one-link model around it.
fn flexible(model: &Model, a: usize, li: usize) -> Result<Flexible, Failure> {
    let link = &model.links[li];
    if let Discretization::Modes(n) = link.method {
        return clamped_modes(model, li, n);
    }
    let mut aux = model.clone();
    let act = &mut aux.actuators[a];
    act.stiffness = None;
    act.gear = None;
    act.coulomb = None;
    act.viscous = None;
    let ir = act.inertia.value;
    aux.chain = vec![ChainItem::Actuator(a), ChainItem::Link(li)];
    aux.inputs.clear();
    aux.experiments.clear();
    // Gravity only to read ∫ρφₖ from ∂V_g/∂η at rest; its value is divided out.
    let g = link.length.clone();
    let gv = g.value;
    aux.gravity = Some(g);
    aux.outputs.retain(|_| false);
    for (signal, name) in [
        (Signal::TipPosition(li), "#tip"),
        (Signal::TipSlope(li), "#slope"),
    ] {
        aux.outputs.push(flexdyn_dsl::model::Output {
            name: name.into(),
            signal,
            rate: false,
            path: String::new(),
            span: link.span,
        });
    }
    let c = continuous::linear_continuous(&aux)?;
    let p = model.param_values();
    let n = c.coords.len();
    let m = eval_matrix(&c.linear.mass, &p, n, n)?;
    let k = eval_matrix(&c.linear.stiffness, &p, n, n)?;
    let cq = eval_matrix(&c.linear.cq, &p, 2, n)?;
    let grav = eval_matrix(std::slice::from_ref(&c.gravity_at_rest), &p, 1, n)?;
    let e = n - 1;
    let mee = m.view((1, 1), (e, e)).into_owned();
    let kee = k.view((1, 1), (e, e)).into_owned();
    let dee =
        flexdyn_runtime::modal::modal_damping(&mee, &kee, &DMatrix::zeros(e, e), &c.modal_damping)
            .map_err(|err| Failure::Numeric(err.to_string()))?;
    let l = link.length.value;
    let mass = link.total_mass();
    let axial = match link.method {
        Discretization::Elements(ne) => Axial::elements(l, mass / l, ne)?,
        Discretization::RitzDegree {
            degree,
            moment_free_tip,
        } => Axial::ritz(l, mass / l, degree, moment_free_tip),
        // User shapes are expressions without their slopes here: no foreshortening (module
        // docs).
        _ => Axial::zeros(e),
    };
    // M_ee − D: the frame's centrifugal softening (module docs).
    let by_diagonals = Diagonals::of([&axial.c, &(&mee - &axial.d), &axial.hl]);
    Ok(Flexible {
        m: mass,
        sx: grav[0] / gv,
        ixx: m[(0, 0)] - ir,
        s: DVector::from_fn(e, |i, _| grav[1 + i] / gv),
        sxk: DVector::from_fn(e, |i, _| m[(0, 1 + i)]),
        mee,
        kee,
        dee,
        tip_w: DVector::from_fn(e, |i, _| cq[(0, 1 + i)]),
        tip_s: DVector::from_fn(e, |i, _| cq[(1, 1 + i)]),
        by_diagonals,
        axial,
        l,
    })
}

/// What link `li` carries, as one body at its tip: the mass and the rotary inertia about the
/// tip of everything outboard (actuator housings and rotors, links, payloads), the chain
/// straight at its nominal pose (every joint angle 0, no deflection). Links count as uniform
/// rods (a rigid link with its own `inertia` about its centre); rotors with their own
/// inertia, since with the joints held they turn with the tip.
fn outboard(model: &Model, li: usize) -> (f64, f64) {
    let Some(at) = model.chain.iter().position(|c| *c == ChainItem::Link(li)) else {
        return (0.0, 0.0);
    };
    let (mut mass, mut inertia, mut d) = (0.0, 0.0, 0.0);
    for item in &model.chain[at + 1..] {
        match *item {
            ChainItem::Actuator(a) => {
                let act = &model.actuators[a];
                let m = act.mass.as_ref().map_or(0.0, |m| m.value);
                mass += m;
                inertia += m * d * d + act.inertia.value;
            }
            ChainItem::Payload(p) => {
                let p = &model.payloads[p];
                mass += p.mass.value;
                inertia += p.mass.value * d * d + p.inertia.as_ref().map_or(0.0, |i| i.value);
            }
            ChainItem::Link(k) => {
                let link = &model.links[k];
                let (m, l) = (link.total_mass(), link.length.value);
                let own = match (&link.method, &link.inertia) {
                    (Discretization::Rigid, Some(i)) => i.value,
                    _ => m * l * l / 12.0,
                };
                mass += m;
                inertia += own + m * (d + 0.5 * l).powi(2);
                d += l;
            }
        }
    }
    (mass, inertia)
}

/// The invariants of a `modes(N)` link in a chain: its shapes are the first N eigenfunctions
/// of the link clamped at its root (in its floating frame, w(0) = w'(0) = 0) and free at its
/// tip, where [`outboard`] lumps what it carries (module docs: why). Normalised as in
/// `flexdyn_runtime::exact::ExactBeam::clamped_modes` to I_c = ρl³/3 + m_o l² + J_o, so
/// K_ee = diag(I_c ωₖ²) exactly; the ρ-integrals Sₖ, S_xk, M_ee by Gauss–Legendre (24 points
/// on 2N + 4 panels: exact to rounding for shapes of N half-waves).
fn clamped_modes(model: &Model, li: usize, n: usize) -> Result<Flexible, Failure> {
    use flexdyn_runtime::exact::{ExactBeam, GaussLegendre};
    let link = &model.links[li];
    let exact = |e: flexdyn_runtime::exact::ExactError| {
        Failure::Numeric(format!("link `{}`: modes({n}): {e}", link.name))
    };
    let (l, mass) = (link.length.value, link.total_mass());
    let rho = mass / l;
    let ei = link.ei.as_ref().map_or(0.0, |e| e.value);
    let (mo, jo) = outboard(model, li);
    let beam = ExactBeam::new(0.0, rho, l, ei, mo)
        .and_then(|b| b.with_payload_inertia(jo))
        .map_err(exact)?;
    let modes = beam.clamped_modes(n).map_err(exact)?;
    let ic = rho * l.powi(3) / 3.0 + mo * l * l + jo;
    // The composite rule's nodes xᵢ and weights ρ wᵢ, and the shapes φₖ(xᵢ), once.
    let gl = GaussLegendre::new(24).map_err(exact)?;
    let panels = 2 * n + 4;
    let h = l / panels as f64;
    let (mut xs, mut ws) = (Vec::new(), Vec::new());
    for p in 0..panels {
        for (x, w) in gl.nodes.iter().zip(&gl.weights) {
            xs.push(h * (p as f64 + 0.5 + 0.5 * x));
            ws.push(0.5 * h * w * rho);
        }
    }
    let phi = modes
        .iter()
        .map(|m| xs.iter().map(|&x| m.displacement(x)).collect())
        .collect::<Result<Vec<Vec<f64>>, _>>()
        .map_err(exact)?;
    let integral = |f: &dyn Fn(usize) -> f64| (0..xs.len()).map(|i| ws[i] * f(i)).sum::<f64>();
    let s = DVector::from_fn(n, |k, _| integral(&|i| phi[k][i]));
    let sxk = DVector::from_fn(n, |k, _| integral(&|i| xs[i] * phi[k][i]));
    let mee = DMatrix::from_fn(n, n, |j, k| integral(&|i| phi[j][i] * phi[k][i]));
    let kee = DMatrix::from_diagonal(&DVector::from_iterator(
        n,
        modes.iter().map(|m| ic * m.omega * m.omega),
    ));
    let axial = Axial::quadrature(l, rho, n, panels, 24, &mut |x, out| {
        for (o, m) in out.iter_mut().zip(&modes) {
            *o = m.derivatives(x).map_err(exact)?[1];
        }
        Ok(())
    })?;
    let ratios: Vec<f64> = link.modal_damping.iter().map(|q| q.value).collect();
    let dee = flexdyn_runtime::modal::modal_damping(&mee, &kee, &DMatrix::zeros(n, n), &ratios)
        .map_err(|err| Failure::Numeric(err.to_string()))?;
    // M_ee − D: the frame's centrifugal softening (module docs).
    let by_diagonals = Diagonals::of([&axial.c, &(&mee - &axial.d), &axial.hl]);
    Ok(Flexible {
        m: mass,
        sx: 0.5 * mass * l,
        ixx: mass * l * l / 3.0,
        s,
        sxk,
        mee,
        kee,
        dee,
        tip_w: DVector::from_iterator(n, modes.iter().map(|m| m.tip_displacement)),
        tip_s: DVector::from_iterator(n, modes.iter().map(|m| m.tip_slope)),
        by_diagonals,
        axial,
        l,
    })
}

fn rot(t: f64) -> Matrix2<f64> {
    Matrix2::new(t.cos(), -t.sin(), t.sin(), t.cos())
}

/// Rotation by +90°.
fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v[1], v[0])
}

/// A linear form of q (a row of coefficients).
type Form = DVector<f64>;

/// A link's tip: its position, the position's Jacobian, its slope's form.
type Tip = (Vector2<f64>, DMatrix<f64>, Form);

/// A chain's bodies, ready to be evaluated at any (q, q̇).
#[derive(Clone, Debug)]
pub struct Chain {
    /// Coordinate names, in the order of q.
    pub coords: Vec<String>,
    flex: Vec<Option<Flexible>>,
    rotor_of: Vec<Option<usize>>,
    first_of: Vec<usize>,
    parts_of: Vec<Vec<f64>>,
    /// M's constant part (n × n, column-major), for [`Chain::equations`].
    m_const: Vec<f64>,
}

/// The chain's equations at one (q, q̇): M(q) q̈ + h(q, q̇) + D q̇ + K q = B u.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// M, D, K, B and the outputs' Jacobians Cq = ∂y/∂q, Cv = ∂y/∂q̇ at q.
    pub linear: NumericModel,
    /// h(q, q̇): the Coriolis and centrifugal forces (Kane: Σ Jᵀ m a_bias over the masses,
    /// and each continuous link's own quadratic velocity terms).
    pub h: DVector<f64>,
    /// The outputs' values y(q, q̇).
    pub y: DVector<f64>,
    /// The gravitational potential V_g(q) (gravity along −y).
    pub potential: f64,
    /// ∂V_g/∂q: Σ m g ∂y/∂q over the masses, and each continuous link's
    /// g ∂/∂p (m r_y + [R a(η)]_y) through its G (a = ∫ρp, module docs).
    pub gravity: DVector<f64>,
    /// Per actuator: its joint angle `ACTUATOR.angle` as a linear form of q.
    pub angles: Vec<Option<DVector<f64>>>,
    /// Per link: the position of its tip.
    pub tips: Vec<Option<Vector2<f64>>>,
}

impl Chain {
    /// The bodies of `model`'s chain (the invariants of each continuous link are assembled
    /// here, once).
    pub fn new(model: &Model) -> Result<Chain, Failure> {
        // First pass: coordinates (named by the language's rule, which generated code shares).
        let coords = model.chain_coordinates();
        let mut next = 0usize;
        let mut flex: Vec<Option<Flexible>> = (0..model.links.len()).map(|_| None).collect();
        let mut pending: Option<usize> = None;
        let mut rotor_of = vec![None; model.actuators.len()];
        let mut first_of = vec![0usize; model.links.len()];
        let mut parts_of: Vec<Vec<f64>> = vec![Vec::new(); model.links.len()];
        let params = model.param_values();
        for item in &model.chain {
            match *item {
                ChainItem::Actuator(a) => {
                    if model.actuators[a].has_rotor_coordinate() {
                        rotor_of[a] = Some(next);
                        next += 1;
                    }
                    pending = Some(a);
                }
                ChainItem::Link(li) => {
                    let link = &model.links[li];
                    let a = pending.take().ok_or_else(|| {
                        Failure::Numeric(format!("link `{}` has no actuator before it", link.name))
                    })?;
                    first_of[li] = next;
                    if is_continuous(link) {
                        let f = flexible(model, a, li)?;
                        next += 1 + f.kee.nrows();
                        flex[li] = Some(f);
                    } else {
                        let l = flexdyn_dsl::lower::lower(
                            model,
                            &link.length.expr,
                            &flexdyn_dsl::lower::Bindings::default(),
                        )?;
                        let lengths = flexdyn_dsl::derive::part_lengths(model, link, &l)?;
                        let env = flexdyn_dsl::sym::Env {
                            params: &params,
                            q: &[],
                            qd: &[],
                            t: 0.0,
                        };
                        parts_of[li] = lengths.iter().map(|e| e.eval(&env)).collect();
                        next += parts_of[li].len();
                    }
                }
                ChainItem::Payload(_) => {}
            }
        }
        if next != coords.len() {
            return Err(Failure::Numeric(format!(
                "internal error: the chain has {next} coordinates and {} names",
                coords.len()
            )));
        }
        // A joint deflection exists only where a lumped link has that joint (`--method` may
        // have made the link continuous): every such output, located, at once.
        let mut missing = flexdyn_dsl::diag::Diagnostics::default();
        for o in &model.outputs {
            if let Signal::JointDeflection(l, i) = o.signal
                && i + 1 >= parts_of[l].len()
            {
                missing.push(
                    flexdyn_dsl::diag::Diagnostic::error(
                        o.span,
                        format!(
                            "output `{}` (`{}`) is not available: link `{}` is discretised by {}",
                            o.name,
                            o.path,
                            model.links[l].name,
                            model.links[l].method.label()
                        ),
                        "a joint deflection of a lumped link only",
                    )
                    .with_help(
                        "a continuous link gives LINK.tip.position and LINK.tip.slope (and their \
                         .rate)",
                    ),
                );
            }
        }
        if !missing.0.is_empty() {
            return Err(missing.into());
        }
        let n = coords.len();
        let mut chain = Chain {
            coords,
            flex,
            rotor_of,
            first_of,
            parts_of,
            m_const: Vec::new(),
        };
        let mut m_const = vec![0.0; n * n];
        chain.assemble(
            model,
            &vec![0.0; n],
            None,
            &mut Work::default(),
            &mut m_const,
            &mut [],
            true,
        );
        chain.m_const = m_const;
        Ok(chain)
    }

    /// Number of coordinates n.
    pub fn dof(&self) -> usize {
        self.coords.len()
    }

    /// The coordinates of a pose with every spring relaxed (no gravity): each link's root
    /// tangent at the previous tip's slope plus its joint angle `joint(actuator)`, lumped
    /// parts in line, no deflection, each elastic rotor at n times its joint angle.
    pub fn relaxed(&self, model: &Model, joint: &dyn Fn(usize) -> f64) -> Vec<f64> {
        let mut q = vec![0.0; self.dof()];
        let mut slope = 0.0;
        let mut pending = None;
        for item in &model.chain {
            match *item {
                ChainItem::Actuator(a) => {
                    if let Some(r) = self.rotor_of[a] {
                        q[r] = model.actuators[a].gear_ratio() * joint(a);
                    }
                    pending = Some(a);
                }
                ChainItem::Link(li) => {
                    let root = slope + pending.take().map_or(0.0, joint);
                    let first = self.first_of[li];
                    // A continuous link: its root angle (its deflections stay 0).
                    let angles = self.parts_of[li].len().max(1);
                    q[first..first + angles].fill(root);
                    slope = root;
                }
                ChainItem::Payload(_) => {}
            }
        }
        q
    }

    /// The equations at (q, q̇).
    pub fn at(&self, model: &Model, q: &[f64], qd: &[f64]) -> Result<Snapshot, Failure> {
        let Chain {
            coords,
            flex,
            rotor_of,
            first_of,
            parts_of,
            ..
        } = self;
        let n = coords.len();
        if q.len() != n || qd.len() != n {
            return Err(Failure::Numeric(format!(
                "the chain has {n} coordinates, the state {} and {}",
                q.len(),
                qd.len()
            )));
        }
        let unit = |i: usize| {
            let mut f = DVector::zeros(n);
            f[i] = 1.0;
            f
        };

        let mut mm = DMatrix::<f64>::zeros(n, n);
        let mut kk = DMatrix::<f64>::zeros(n, n);
        let mut dd = DMatrix::<f64>::zeros(n, n);
        let mut bb = DMatrix::<f64>::zeros(n, model.inputs.len());
        let add_quadratic = |m: &mut DMatrix<f64>, c: f64, f: &Form| {
            if c != 0.0 {
                *m += f * f.transpose() * c;
            }
        };
        // Tip of the body so far: its position P, the Jacobian JP (2 × n) of P, its slope's
        // form JΘ, and P's bias acceleration a = J̇P q̇ (the acceleration at q̈ = 0).
        let qdv = DVector::from_column_slice(qd);
        let mut pos = Vector2::zeros();
        let mut jp = DMatrix::<f64>::zeros(2, n);
        let mut js: Form = DVector::zeros(n);
        let mut bias = Vector2::zeros();
        let mut h = DVector::<f64>::zeros(n);
        let grav = model.gravity_value();
        let mut potential = 0.0;
        let mut gvec = DVector::<f64>::zeros(n);
        // A point mass's weight: m g y into V_g, m g ∂y/∂q into its gradient.
        let weigh = |v: &mut f64, gv: &mut DVector<f64>, m: f64, y: f64, j: &DMatrix<f64>| {
            if grav != 0.0 && m != 0.0 {
                *v += m * grav * y;
                for i in 0..j.ncols() {
                    gv[i] += m * grav * j[(1, i)];
                }
            }
        };
        let mut angle_form: Vec<Option<Form>> = vec![None; model.actuators.len()];
        let mut torque_form: Vec<Option<Form>> = vec![None; model.actuators.len()];
        let mut reducer_form: Vec<Option<Form>> = vec![None; model.actuators.len()];
        let mut tips: Vec<Option<Tip>> = vec![None; model.links.len()];
        let mut pending: Option<usize> = None;
        // A point mass m with position Jacobian J and bias acceleration a: Jᵀ m J into M and
        // Jᵀ m a into h (Kane's form of Lagrange's equations).
        let point = |mm: &mut DMatrix<f64>,
                     h: &mut DVector<f64>,
                     m: f64,
                     j: &DMatrix<f64>,
                     a: &Vector2<f64>| {
            if m != 0.0 {
                *mm += j.transpose() * j * m;
                *h += j.transpose() * (a * m);
            }
        };
        for item in &model.chain {
            match *item {
                ChainItem::Actuator(a) => {
                    if let Some(m) = &model.actuators[a].mass {
                        point(&mut mm, &mut h, m.value, &jp, &bias);
                        weigh(&mut potential, &mut gvec, m.value, pos[1], &jp);
                    }
                    pending = Some(a);
                }
                ChainItem::Payload(pl) => {
                    let pl = &model.payloads[pl];
                    point(&mut mm, &mut h, pl.mass.value, &jp, &bias);
                    weigh(&mut potential, &mut gvec, pl.mass.value, pos[1], &jp);
                    if let Some(i) = &pl.inertia {
                        add_quadratic(&mut mm, i.value, &js);
                    }
                }
                ChainItem::Link(li) => {
                    let link = &model.links[li];
                    let a = pending.take().unwrap_or_default();
                    let act = &model.actuators[a];
                    let root = first_of[li];
                    // Joint angle φ = θ_root − Θ_prev; the rotor, its friction, its drive.
                    let phi = unit(root) - &js;
                    let gear = act.gear_ratio();
                    let ir = act.inertia.value;
                    let cr = act.viscous.as_ref().map_or(0.0, |c| c.value);
                    match (rotor_of[a], &act.stiffness) {
                        (Some(r), Some(ke)) => {
                            add_quadratic(&mut mm, ir, &(&js + unit(r)));
                            add_quadratic(&mut dd, cr, &unit(r));
                            let stretch = unit(r) / gear - &phi;
                            add_quadratic(&mut kk, ke.value, &stretch);
                            reducer_form[a] = Some(&stretch * ke.value);
                            torque_form[a] = Some(unit(r));
                            angle_form[a] = Some(unit(r) / gear);
                        }
                        _ => {
                            add_quadratic(&mut mm, ir, &(&js + &phi * gear));
                            add_quadratic(&mut dd, cr, &(&phi * gear));
                            torque_form[a] = Some(&phi * gear);
                            angle_form[a] = Some(phi);
                        }
                    }
                    if let Some(f) = &flex[li] {
                        let e = f.s.len();
                        let th = q[root];
                        let eta = DVector::from_fn(e, |i, _| q[root + 1 + i]);
                        let r = rot(th);
                        // G = [JP; e_θ; E] (3 + e rows).
                        let mut g = DMatrix::<f64>::zeros(3 + e, n);
                        g.view_mut((0, 0), (2, n)).copy_from(&jp);
                        g[(2, root)] = 1.0;
                        for i in 0..e {
                            g[(3 + i, root + 1 + i)] = 1.0;
                        }
                        // Foreshortening: the frame's points at [x − ½ηᵀH(x)η; w(x)], kept to
                        // second order in η in T (module docs). a = ∫ρp = (S_x − ½ηᵀCη, Sᵀη),
                        // a_η = ∂a/∂η = [−(Cη)ᵀ; Sᵀ].
                        let ax = &f.axial;
                        let c_eta = &ax.c * &eta;
                        let a_vec = Vector2::new(f.sx - 0.5 * eta.dot(&c_eta), f.s.dot(&eta));
                        let a_eta = |k: usize| Vector2::new(-c_eta[k], f.s[k]);
                        let soft = &f.mee - &ax.d;
                        let mut big = DMatrix::<f64>::zeros(3 + e, 3 + e);
                        big[(0, 0)] = f.m;
                        big[(1, 1)] = f.m;
                        let rtheta = r * perp(a_vec);
                        for i in 0..2 {
                            big[(i, 2)] = rtheta[i];
                            big[(2, i)] = rtheta[i];
                        }
                        for k in 0..e {
                            let c = r * a_eta(k);
                            for i in 0..2 {
                                big[(i, 3 + k)] = c[i];
                                big[(3 + k, i)] = c[i];
                            }
                            big[(2, 3 + k)] = f.sxk[k];
                            big[(3 + k, 2)] = f.sxk[k];
                        }
                        big[(2, 2)] = f.ixx + (eta.transpose() * &soft * &eta)[0];
                        big.view_mut((3, 3), (e, e)).copy_from(&f.mee);
                        // h: Gᵀ(𝕄 Ġq̇ + the body's quadratic velocity terms), Ġq̇ = (a_P, 0, 0):
                        // −θ̇² R a + 2θ̇ R S a_η η̇ + R (−η̇ᵀCη̇, 0) on r, 2θ̇ ηᵀ(M_ee − D) η̇ on θ,
                        // −θ̇² (M_ee − D) η on η (module docs).
                        let w = qd[root];
                        let etad = DVector::from_fn(e, |i, _| qd[root + 1 + i]);
                        let a_dot = Vector2::new(-c_eta.dot(&etad), f.s.dot(&etad));
                        let mut qvv = DVector::<f64>::zeros(3 + e);
                        let on_r = -(r * a_vec) * (w * w)
                            + r * perp(a_dot) * (2.0 * w)
                            + r * Vector2::new(-etad.dot(&(&ax.c * &etad)), 0.0);
                        qvv[0] = on_r[0];
                        qvv[1] = on_r[1];
                        qvv[2] = 2.0 * w * (eta.transpose() * &soft * &etad)[0];
                        let cent = &soft * &eta * (-w * w);
                        for i in 0..e {
                            qvv[3 + i] = cent[i];
                        }
                        let mut gdq = DVector::<f64>::zeros(3 + e);
                        gdq[0] = bias[0];
                        gdq[1] = bias[1];
                        h += g.transpose() * (&big * gdq + qvv);
                        if grav != 0.0 {
                            // V_g = g (m r_y + [R a]_y); ∂/∂p = g (0, m, [R S a]_y, [R a_η]_y).
                            potential += grav * (f.m * pos[1] + (r * a_vec)[1]);
                            let mut dp = DVector::<f64>::zeros(3 + e);
                            dp[1] = grav * f.m;
                            dp[2] = grav * (r * perp(a_vec))[1];
                            for k in 0..e {
                                dp[3 + k] = grav * (r * a_eta(k))[1];
                            }
                            gvec += g.transpose() * dp;
                        }
                        mm += g.transpose() * big * &g;
                        for i in 0..e {
                            for j in 0..e {
                                kk[(root + 1 + i, root + 1 + j)] += f.kee[(i, j)];
                                dd[(root + 1 + i, root + 1 + j)] += f.dee[(i, j)];
                            }
                        }
                        // The tip, foreshortened: L = [l − ½ηᵀH(l)η; w(l)], L_η = [−(H(l)η)ᵀ;
                        // φ(l)ᵀ].
                        let hl_eta = &ax.hl * &eta;
                        let local = Vector2::new(f.l - 0.5 * eta.dot(&hl_eta), f.tip_w.dot(&eta));
                        let local_dot = Vector2::new(-hl_eta.dot(&etad), f.tip_w.dot(&etad));
                        pos += r * local;
                        // The tip's bias: −θ̇² R L + 2θ̇ R S L_η η̇ + R (−η̇ᵀH(l)η̇, 0).
                        bias += -(r * local) * (w * w)
                            + r * perp(local_dot) * (2.0 * w)
                            + r * Vector2::new(-etad.dot(&(&ax.hl * &etad)), 0.0);
                        let dtheta = r * perp(local);
                        for i in 0..2 {
                            for j in 0..n {
                                jp[(i, j)] += dtheta[i] * g[(2, j)];
                            }
                        }
                        for k in 0..e {
                            let dk = r * Vector2::new(-hl_eta[k], f.tip_w[k]);
                            for i in 0..2 {
                                jp[(i, root + 1 + k)] += dk[i];
                            }
                        }
                        js = unit(root);
                        for k in 0..e {
                            js[root + 1 + k] += f.tip_s[k];
                        }
                    } else {
                        let lengths = &parts_of[li];
                        let mass = link.total_mass();
                        let l = link.length.value;
                        let rotary = matches!(
                            link.method,
                            Discretization::Lumped {
                                rotary_inertia: true,
                                ..
                            }
                        );
                        for (k, lk) in lengths.iter().enumerate() {
                            let c = root + k;
                            let mk = mass * lk / l;
                            let along = Vector2::new(q[c].cos(), q[c].sin());
                            let e_perp = perp(along);
                            let mut jc = jp.clone();
                            for i in 0..2 {
                                jc[(i, c)] += 0.5 * lk * e_perp[i];
                            }
                            // The centre's bias: the root's, minus q̇_c² (l_k/2) e(q_c).
                            let centre_bias = bias - along * (0.5 * lk * qd[c] * qd[c]);
                            point(&mut mm, &mut h, mk, &jc, &centre_bias);
                            weigh(
                                &mut potential,
                                &mut gvec,
                                mk,
                                pos[1] + 0.5 * lk * along[1],
                                &jc,
                            );
                            let own = match (&link.method, &link.inertia) {
                                (Discretization::Rigid, Some(i)) => i.value,
                                (Discretization::Rigid, None) => mk * lk * lk / 12.0,
                                _ if rotary => mk * lk * lk / 12.0,
                                _ => 0.0,
                            };
                            mm[(c, c)] += own;
                            pos += along * *lk;
                            bias -= along * (lk * qd[c] * qd[c]);
                            for i in 0..2 {
                                jp[(i, c)] += lk * e_perp[i];
                            }
                        }
                        if let Discretization::Lumped {
                            joints, stiffness, ..
                        } = &link.method
                        {
                            let ei = link.ei.as_ref().map_or(0.0, |e| e.value);
                            let cj = link.joint_damping.as_ref().map_or(0.0, |c| c.value);
                            for j in 0..*joints {
                                let rel = unit(root + j + 1) - unit(root + j);
                                let kj = match stiffness {
                                    StiffnessRule::Seed => ei * *joints as f64 / l,
                                    StiffnessRule::Local => {
                                        ei / (0.5 * (lengths[j] + lengths[j + 1]))
                                    }
                                };
                                add_quadratic(&mut kk, kj, &rel);
                                add_quadratic(&mut dd, cj, &rel);
                            }
                        }
                        js = unit(root + lengths.len() - 1);
                    }
                    tips[li] = Some((pos, jp.clone(), js.clone()));
                }
            }
        }
        for (col, inp) in model.inputs.iter().enumerate() {
            if let Some(f) = &torque_form[inp.actuator] {
                bb.set_column(col, f);
            }
        }
        let no = model.outputs.len();
        let mut y = DVector::zeros(no);
        let mut cq = DMatrix::zeros(no, n);
        let mut cv = DMatrix::zeros(no, n);
        for (r, o) in model.outputs.iter().enumerate() {
            let row: Form = match &o.signal {
                Signal::ActuatorAngle(a) => angle_form[*a].clone(),
                Signal::OutputTorque(a) => reducer_form[*a].clone(),
                Signal::TipPosition(l) => tips[*l]
                    .as_ref()
                    .map(|(_, j, _)| DVector::from_fn(n, |i, _| j[(1, i)])),
                Signal::TipSlope(l) => tips[*l].as_ref().map(|(_, _, s)| s.clone()),
                Signal::JointDeflection(l, i) => {
                    let parts = parts_of[*l].len();
                    (i + 1 < parts).then(|| unit(first_of[*l] + i + 1) - unit(first_of[*l] + i))
                }
            }
            .ok_or_else(|| {
                Failure::Usage(format!("output `{}` is not defined for this chain", o.name))
            })?;
            // The value: linear forms of q, except a tip's position (its absolute y).
            let value = match &o.signal {
                Signal::TipPosition(l) if !o.rate => tips[*l].as_ref().map_or(0.0, |t| t.0[1]),
                _ => row.dot(&if o.rate {
                    qdv.clone()
                } else {
                    DVector::from_column_slice(q)
                }),
            };
            y[r] = value;
            if o.rate {
                cv.set_row(r, &row.transpose());
            } else {
                cq.set_row(r, &row.transpose());
            }
        }
        let linear = NumericModel {
            coords: coords.clone(),
            inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
            outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
            m: mm,
            d: dd,
            k: kk,
            b: bb,
            cq,
            cv,
        };
        Ok(Snapshot {
            linear,
            h,
            y,
            potential,
            gravity: gvec,
            angles: angle_form,
            tips: tips.iter().map(|t| t.as_ref().map(|t| t.0)).collect(),
        })
    }
}

/// Preallocated storage for [`Chain::equations`], sized on first use: the tip's position
/// Jacobian (its two rows), its slope's form, a joint's form and a link's η-sized products.
#[derive(Clone, Debug, Default)]
pub struct Work {
    jx: Vec<f64>,
    jy: Vec<f64>,
    js: Vec<f64>,
    form: Vec<f64>,
    /// C η, (M_ee − D) η, H(l) η, C η̇, H(l) η̇ and the columns R a_η(k) (x and y).
    c_eta: Vec<f64>,
    soft_eta: Vec<f64>,
    hl_eta: Vec<f64>,
    c_etad: Vec<f64>,
    hl_etad: Vec<f64>,
    col_x: Vec<f64>,
    col_y: Vec<f64>,
}

impl Work {
    fn size(&mut self, n: usize) {
        for v in [
            &mut self.jx,
            &mut self.jy,
            &mut self.js,
            &mut self.form,
            &mut self.c_eta,
            &mut self.soft_eta,
            &mut self.hl_eta,
            &mut self.c_etad,
            &mut self.hl_etad,
            &mut self.col_x,
            &mut self.col_y,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
    }
}

/// A square symmetric-or-not matrix by its diagonals A[i, i + d], d = −b, …, b (the band
/// holding its nonzeros; zero-padded to length e each). Why: a link's element matrices are
/// banded (b = 3 for Hermite elements), a shape basis's dense (b = e − 1), and the product
/// by diagonals runs a few long contiguous loops where a banded column loop runs many short
/// ones.
#[derive(Clone, Debug)]
struct Diagonals {
    e: usize,
    b: usize,
    /// Diagonal d at [(d + b) e, (d + b + 1) e).
    diag: Vec<f64>,
}

impl Diagonals {
    /// The diagonals of each of `a` (square, the same size) over their common band.
    fn of<const K: usize>(a: [&DMatrix<f64>; K]) -> [Diagonals; K] {
        let e = a.first().map_or(0, |a| a.nrows());
        let mut b = 0;
        for a in &a {
            for j in 0..e {
                for i in 0..e {
                    if a[(i, j)] != 0.0 {
                        b = b.max(i.abs_diff(j));
                    }
                }
            }
        }
        a.map(|a| {
            let mut diag = vec![0.0; (2 * b + 1) * e];
            for (k, d) in (-(b as isize)..=b as isize).enumerate() {
                for i in 0..e {
                    let j = i as isize + d;
                    if (0..e as isize).contains(&j) {
                        diag[k * e + i] = a[(i, j as usize)];
                    }
                }
            }
            Diagonals { e, b, diag }
        })
    }
}

/// yₖ = Aₖ x for matrices of the same band (the first e entries of x and of each yₖ).
fn mat_vecs<const K: usize>(a: [&Diagonals; K], x: &[f64], y: [&mut [f64]; K]) {
    let Some(first) = a.first() else {
        return;
    };
    let (e, b) = (first.e, first.b);
    let x = &x[..e];
    let mut y = y.map(|y| &mut y[..e]);
    for y in &mut y {
        y.fill(0.0);
    }
    for k in 0..=2 * b {
        // Rows i with i + d inside: y[i] += A[i, i + d] x[i + d].
        let (rows, cols) = if k >= b {
            let d = k - b;
            (0..e.saturating_sub(d), d..e)
        } else {
            let d = b - k;
            (d.min(e)..e, 0..e.saturating_sub(d))
        };
        for (a, y) in a.iter().zip(&mut y) {
            let diag = &a.diag[k * e..(k + 1) * e][rows.clone()];
            for ((yi, aii), xj) in y[rows.clone()].iter_mut().zip(diag).zip(&x[cols.clone()]) {
                *yi += aii * xj;
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The masses gathered at the current tip, whose Jacobian (jx, jy) is the same for all of
/// them until the chain moves on: μ Jᵀ J into M and Jᵀ F into h + ∂V_g/∂q at once, one
/// rank-2 update for the actuator housing, the next link's frame and the payload at a tip.
#[derive(Default)]
struct AtTip {
    mass: f64,
    force: Vector2<f64>,
}

impl AtTip {
    /// M[..hi, ..hi] += μ (jx jxᵀ + jy jyᵀ), hg[..hi] += jx F_x + jy F_y.
    fn flush(
        &mut self,
        n: usize,
        hi: usize,
        jx: &[f64],
        jy: &[f64],
        m: &mut [f64],
        hg: &mut [f64],
    ) {
        let (mu, f) = (self.mass, self.force);
        if mu != 0.0 {
            let (jx, jy) = (&jx[..hi], &jy[..hi]);
            for j in 0..hi {
                let (ax, ay) = (mu * jx[j], mu * jy[j]);
                if ax == 0.0 && ay == 0.0 {
                    continue;
                }
                for ((mij, xi), yi) in m[j * n..j * n + hi].iter_mut().zip(jx).zip(jy) {
                    *mij += xi * ax + yi * ay;
                }
            }
        }
        if f != Vector2::zeros() {
            for ((h, xi), yi) in hg[..hi].iter_mut().zip(&jx[..hi]).zip(&jy[..hi]) {
                *h += xi * f[0] + yi * f[1];
            }
        }
        *self = AtTip::default();
    }
}

/// M[lo..hi, lo..hi] += c f fᵀ (f zero outside [lo, hi)).
fn add_form(m: &mut [f64], n: usize, c: f64, f: &[f64], (lo, hi): (usize, usize)) {
    if c == 0.0 {
        return;
    }
    for j in lo..hi {
        let cf = c * f[j];
        if cf != 0.0 {
            for (mij, fi) in m[j * n + lo..j * n + hi].iter_mut().zip(&f[lo..hi]) {
                *mij += fi * cf;
            }
        }
    }
}

/// The smallest range holding [lo, hi) and i.
fn with(lo: usize, hi: usize, i: usize) -> (usize, usize) {
    if lo == hi {
        (i, i + 1)
    } else {
        (lo.min(i), hi.max(i + 1))
    }
}

impl Chain {
    /// The nonlinear integrator's part of [`Chain::at`], without allocating: M(q) into `m`
    /// (n × n, column-major) and, given q̇, h(q, q̇) + ∂V_g/∂q into `hg` (left alone without
    /// it). What is constant (K, D, B), the outputs and the potential are not formed, and M's
    /// constant part (the rotors' and payloads' inertias on their constant forms, each
    /// link's M_ee and S_xk, the parts' own inertias) is copied, assembled once by
    /// [`Chain::new`]. Each body's G is used by its blocks: a body's position Jacobian has
    /// entries only in the columns of the coordinates inboard of it, its frame's rows are
    /// unit rows, so Gᵀ𝕄G is a rank-2 update of the inboard block, two strips and the link's
    /// own (1 + e)² block; the masses sharing a tip (housing, the next frame's m, a payload)
    /// are summed first. `model` is the one the chain was made of; `q`, `qd` have n entries.
    pub fn equations(
        &self,
        model: &Model,
        q: &[f64],
        qd: Option<&[f64]>,
        w: &mut Work,
        m: &mut [f64],
        hg: &mut [f64],
    ) {
        m.copy_from_slice(&self.m_const);
        self.assemble(model, q, qd, w, m, hg, false);
    }

    /// [`Chain::equations`]' sums into `m` (and `hg`): M's constant part alone if `constant`
    /// (q̇ ignored), else the rest.
    #[allow(clippy::too_many_arguments)]
    fn assemble(
        &self,
        model: &Model,
        q: &[f64],
        qd: Option<&[f64]>,
        w: &mut Work,
        m: &mut [f64],
        hg: &mut [f64],
        constant: bool,
    ) {
        let qd = if constant { None } else { qd };
        let n = self.dof();
        assert!(q.len() == n && m.len() == n * n && qd.is_none_or(|v| v.len() == n));
        if w.jx.len() != n {
            w.size(n);
        }
        let Work {
            jx,
            jy,
            js,
            form,
            c_eta,
            soft_eta,
            hl_eta,
            c_etad,
            hl_etad,
            col_x,
            col_y,
        } = w;
        jx.fill(0.0);
        jy.fill(0.0);
        js.fill(0.0);
        if qd.is_some() {
            hg[..n].fill(0.0);
        }
        let grav = model.gravity_value();
        // Gravity's force on a mass at the tip is m g ∂y/∂q: F = (0, m g) in the tip's frame.
        let weight = |mass: f64| Vector2::new(0.0, mass * grav);
        // The tip so far: (jx, jy) vanish from column `hi` on, js outside [s_lo, s_hi); its
        // bias acceleration (only with q̇).
        let (mut hi, mut s_lo, mut s_hi) = (0usize, 0usize, 0usize);
        let mut bias = Vector2::zeros();
        let mut tip = AtTip::default();
        let mut pending: Option<usize> = None;
        for item in &model.chain {
            match *item {
                ChainItem::Actuator(a) => {
                    if let Some(mass) = &model.actuators[a].mass
                        && !constant
                    {
                        tip.mass += mass.value;
                        if qd.is_some() {
                            tip.force += bias * mass.value + weight(mass.value);
                        }
                    }
                    pending = Some(a);
                }
                ChainItem::Payload(pl) => {
                    let pl = &model.payloads[pl];
                    if !constant {
                        tip.mass += pl.mass.value;
                    }
                    if qd.is_some() {
                        tip.force += bias * pl.mass.value + weight(pl.mass.value);
                    }
                    if let Some(i) = &pl.inertia
                        && constant
                    {
                        add_form(m, n, i.value, js, (s_lo, s_hi));
                    }
                }
                ChainItem::Link(li) => {
                    let link = &model.links[li];
                    let a = pending.take().unwrap_or_default();
                    let act = &model.actuators[a];
                    let root = self.first_of[li];
                    debug_assert!(hi <= root && s_hi <= root);
                    // The rotor's inertia on its angular velocity's form (constant: no h).
                    let ir = act.inertia.value;
                    let range = match (self.rotor_of[a], &act.stiffness) {
                        (Some(r), Some(_)) => {
                            let range = with(s_lo, s_hi, r);
                            form[range.0..range.1].fill(0.0);
                            form[s_lo..s_hi].copy_from_slice(&js[s_lo..s_hi]);
                            form[r] += 1.0;
                            range
                        }
                        _ => {
                            // js + gear (e_root − js), as `at` forms it.
                            let gear = act.gear_ratio();
                            let range = with(s_lo, s_hi, root);
                            for i in range.0..range.1 {
                                let e_i = if i == root { 1.0 } else { 0.0 };
                                form[i] = js[i] + (e_i - js[i]) * gear;
                            }
                            range
                        }
                    };
                    if constant {
                        add_form(m, n, ir, form, range);
                    }
                    if let Some(f) = &self.flex[li] {
                        let e = f.s.len();
                        let (eta, etas) = (&q[root + 1..root + 1 + e], root + 1..root + 1 + e);
                        let (sin, cos) = q[root].sin_cos();
                        let r = Matrix2::new(cos, -sin, sin, cos);
                        let [dc, dsoft, dhl] = &f.by_diagonals;
                        mat_vecs([dc, dsoft, dhl], eta, [c_eta, soft_eta, hl_eta]);
                        let a_vec = Vector2::new(
                            f.sx - 0.5 * dot(eta, &c_eta[..e]),
                            dot(f.s.as_slice(), eta),
                        );
                        let rtheta = r * perp(a_vec);
                        for k in 0..e {
                            let c = r * Vector2::new(-c_eta[k], f.s[k]);
                            col_x[k] = c[0];
                            col_y[k] = c[1];
                        }
                        // The frame's m at the root (the tip so far): its share of 𝕄_rr.
                        if !constant {
                            tip.mass += f.m;
                        }
                        // The strips 𝕄_rθ, 𝕄_rη through the inboard Jacobian, and the link's
                        // own block.
                        if constant {
                            m[root * n + root] += f.ixx;
                            for k in 0..e {
                                m[(root + 1 + k) * n + root] += f.sxk[k];
                                m[root * n + root + 1 + k] += f.sxk[k];
                                let col = &mut m[(root + 1 + k) * n + root + 1..][..e];
                                for (mij, v) in col.iter_mut().zip(&f.mee.as_slice()[k * e..][..e])
                                {
                                    *mij += v;
                                }
                            }
                        } else {
                            for (k, (cx, cy)) in std::iter::once((rtheta[0], rtheta[1]))
                                .chain(col_x[..e].iter().copied().zip(col_y[..e].iter().copied()))
                                .enumerate()
                            {
                                let c = root + k;
                                let strip = &mut m[c * n..c * n + hi];
                                for ((mij, x), y) in strip.iter_mut().zip(&jx[..hi]).zip(&jy[..hi])
                                {
                                    *mij += x * cx + y * cy;
                                }
                                // Its mirror, row c (strided).
                                for j in 0..hi {
                                    m[j * n + c] += jx[j] * cx + jy[j] * cy;
                                }
                            }
                            m[root * n + root] += dot(eta, &soft_eta[..e]);
                        }
                        // The tip, foreshortened: L = [l − ½ηᵀH(l)η; w(l)].
                        let local = Vector2::new(
                            f.l - 0.5 * dot(eta, &hl_eta[..e]),
                            dot(f.tip_w.as_slice(), eta),
                        );
                        if let Some(qd) = qd {
                            // Gᵀ(𝕄 Ġq̇ + the quadratic velocity terms), Ġq̇ = (bias, 0, 0), and
                            // gravity's Gᵀ g (0, m, [R S a]_y, [R a_η]_y) (as `at`).
                            let wr = qd[root];
                            let etad = &qd[etas.clone()];
                            mat_vecs([dc, dhl], etad, [c_etad, hl_etad]);
                            let a_dot =
                                Vector2::new(-dot(&c_eta[..e], etad), dot(f.s.as_slice(), etad));
                            let on_r = -(r * a_vec) * (wr * wr)
                                + r * perp(a_dot) * (2.0 * wr)
                                + r * Vector2::new(-dot(etad, &c_etad[..e]), 0.0);
                            tip.force += bias * f.m + on_r + weight(f.m);
                            hg[root] += rtheta.dot(&bias)
                                + 2.0 * wr * dot(&soft_eta[..e], etad)
                                + grav * rtheta[1];
                            for k in 0..e {
                                hg[root + 1 + k] += col_x[k] * bias[0]
                                    + col_y[k] * bias[1]
                                    + soft_eta[k] * (-wr * wr)
                                    + grav * col_y[k];
                            }
                            // The foreshortened tip's bias: −θ̇² R L + 2θ̇ R S L_η η̇ +
                            // R (−η̇ᵀH(l)η̇, 0).
                            let local_dot = Vector2::new(
                                -dot(&hl_eta[..e], etad),
                                dot(f.tip_w.as_slice(), etad),
                            );
                            bias += -(r * local) * (wr * wr)
                                + r * perp(local_dot) * (2.0 * wr)
                                + r * Vector2::new(-dot(etad, &hl_etad[..e]), 0.0);
                        }
                        // The chain moves on to the tip: flush what sat at the root.
                        tip.flush(n, hi, jx, jy, m, hg);
                        let dtheta = r * perp(local);
                        jx[root] += dtheta[0];
                        jy[root] += dtheta[1];
                        for k in 0..e {
                            let dk = r * Vector2::new(-hl_eta[k], f.tip_w[k]);
                            jx[root + 1 + k] += dk[0];
                            jy[root + 1 + k] += dk[1];
                        }
                        hi = root + 1 + e;
                        js[s_lo..s_hi].fill(0.0);
                        js[root] = 1.0;
                        js[etas.clone()].copy_from_slice(f.tip_s.as_slice());
                        (s_lo, s_hi) = (root, root + 1 + e);
                    } else {
                        let lengths = &self.parts_of[li];
                        let mass = link.total_mass();
                        let l = link.length.value;
                        let rotary = matches!(
                            link.method,
                            Discretization::Lumped {
                                rotary_inertia: true,
                                ..
                            }
                        );
                        tip.flush(n, hi, jx, jy, m, hg);
                        for (k, lk) in lengths.iter().enumerate() {
                            let c = root + k;
                            let mk = mass * lk / l;
                            let (sin, cos) = q[c].sin_cos();
                            let along = Vector2::new(cos, sin);
                            let e_perp = perp(along);
                            // The part's centre: the root's Jacobian plus (l_k/2) e⊥ in column c.
                            let (x0, y0) = (jx[c], jy[c]);
                            jx[c] = x0 + 0.5 * lk * e_perp[0];
                            jy[c] = y0 + 0.5 * lk * e_perp[1];
                            if !constant {
                                tip.mass = mk;
                            }
                            if let Some(qd) = qd {
                                // The centre's bias: the root's, minus q̇_c² (l_k/2) e(q_c).
                                let centre = bias - along * (0.5 * lk * qd[c] * qd[c]);
                                tip.force = centre * mk + weight(mk);
                                bias -= along * (lk * qd[c] * qd[c]);
                            }
                            tip.flush(n, c + 1, jx, jy, m, hg);
                            jx[c] = x0 + lk * e_perp[0];
                            jy[c] = y0 + lk * e_perp[1];
                            let own = match (&link.method, &link.inertia) {
                                (Discretization::Rigid, Some(i)) => i.value,
                                (Discretization::Rigid, None) => mk * lk * lk / 12.0,
                                _ if rotary => mk * lk * lk / 12.0,
                                _ => 0.0,
                            };
                            if constant {
                                m[c * n + c] += own;
                            }
                            hi = c + 1;
                        }
                        js[s_lo..s_hi].fill(0.0);
                        let last = root + lengths.len() - 1;
                        js[last] = 1.0;
                        (s_lo, s_hi) = (last, last + 1);
                    }
                }
            }
        }
        tip.flush(n, hi, jx, jy, m, hg);
    }
}

/// The linear model of a chain with continuous links at `q` (absolute coordinates, the order
/// of the module docs; `None`: rest): M(q), K, D, B and the outputs' Jacobians, without
/// gravity's stiffness (`crate::pose` adds it at an equilibrium).
pub fn linear_model(model: &Model, q: Option<&[f64]>) -> Result<NumericModel, Failure> {
    let chain = Chain::new(model)?;
    let rest = vec![0.0; chain.dof()];
    Ok(chain.at(model, q.unwrap_or(&rest), &rest)?.linear)
}

/// A chain with continuous links as the nonlinear integrator's mechanics: M(q) and
/// f = B u − h(q, q̇) − ∂V_g/∂q − D q̇ − K q from [`Chain::equations`] (K, D and B are
/// constant: taken once from [`Chain::at`], applied by their nonzeros), in storage kept from
/// call to call.
#[derive(Debug)]
pub struct ChainMechanics<'a> {
    chain: Chain,
    model: &'a Model,
    k: DMatrix<f64>,
    d: DMatrix<f64>,
    /// The nonzeros (row, column, value) of K, D and B.
    k_nz: Vec<(usize, usize, f64)>,
    d_nz: Vec<(usize, usize, f64)>,
    b_nz: Vec<(usize, usize, f64)>,
    scratch: std::cell::RefCell<Scratch>,
}

/// [`ChainMechanics`]' storage: the assembly's, h + ∂V_g/∂q, and an M for `forces` alone.
#[derive(Debug, Default)]
struct Scratch {
    work: Work,
    hg: Vec<f64>,
    m: Vec<f64>,
}

impl<'a> ChainMechanics<'a> {
    /// The mechanics of `model`'s chain.
    pub fn new(model: &'a Model) -> Result<Self, Failure> {
        let chain = Chain::new(model)?;
        let n = chain.dof();
        let rest = vec![0.0; n];
        let lin = chain.at(model, &rest, &rest)?.linear;
        Ok(ChainMechanics {
            k_nz: crate::simulate::nonzeros(&lin.k),
            d_nz: crate::simulate::nonzeros(&lin.d),
            b_nz: crate::simulate::nonzeros(&lin.b),
            chain,
            model,
            k: lin.k,
            d: lin.d,
            scratch: std::cell::RefCell::new(Scratch {
                work: Work::default(),
                hg: vec![0.0; n],
                m: vec![0.0; n * n],
            }),
        })
    }

    /// `f = B u − (h + ∂V_g/∂q) − D q̇ − K q` of the assembled `hg`.
    fn forces_of(&self, hg: &[f64], q: &[f64], qd: &[f64], u: &[f64], f: &mut [f64]) {
        let n = self.chain.dof();
        for (fi, h) in f[..n].iter_mut().zip(hg) {
            *fi = -h;
        }
        for &(i, j, v) in &self.b_nz {
            f[i] += v * u.get(j).copied().unwrap_or(f64::NAN);
        }
        for &(i, j, v) in &self.d_nz {
            f[i] -= v * qd[j];
        }
        for &(i, j, v) in &self.k_nz {
            f[i] -= v * q[j];
        }
    }

    /// Slices of the wrong length read as NaN (the trait's contract), never a panic.
    fn fits(&self, q: &[f64], qd: Option<&[f64]>) -> bool {
        let n = self.chain.dof();
        q.len() == n && qd.is_none_or(|v| v.len() == n)
    }

    fn snapshot(&self, q: &[f64], qd: &[f64]) -> Option<Snapshot> {
        if !self.fits(q, Some(qd)) {
            return None;
        }
        self.chain.at(self.model, q, qd).ok()
    }
}

impl flexdyn_runtime::sim::nonlinear::Mechanics for ChainMechanics<'_> {
    fn dof(&self) -> usize {
        self.chain.dof()
    }
    fn outputs(&self) -> usize {
        self.model.outputs.len()
    }
    fn mass(&self, q: &[f64], m: &mut DMatrix<f64>) {
        if !self.fits(q, None) || m.len() != q.len() * q.len() {
            m.fill(f64::NAN);
            return;
        }
        let s = &mut *self.scratch.borrow_mut();
        self.chain
            .equations(self.model, q, None, &mut s.work, m.as_mut_slice(), &mut []);
    }
    fn forces(&self, q: &[f64], qd: &[f64], u: &[f64], f: &mut [f64]) {
        if !self.fits(q, Some(qd)) {
            f.fill(f64::NAN);
            return;
        }
        let s = &mut *self.scratch.borrow_mut();
        self.chain
            .equations(self.model, q, Some(qd), &mut s.work, &mut s.m, &mut s.hg);
        self.forces_of(&s.hg, q, qd, u, f);
    }
    fn mass_forces(&self, q: &[f64], qd: &[f64], u: &[f64], m: &mut DMatrix<f64>, f: &mut [f64]) {
        // One assembly for both (the default would assemble the chain twice).
        if !self.fits(q, Some(qd)) || m.len() != q.len() * q.len() {
            m.fill(f64::NAN);
            f.fill(f64::NAN);
            return;
        }
        let s = &mut *self.scratch.borrow_mut();
        self.chain.equations(
            self.model,
            q,
            Some(qd),
            &mut s.work,
            m.as_mut_slice(),
            &mut s.hg,
        );
        self.forces_of(&s.hg, q, qd, u, f);
    }
    fn output(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        match self.snapshot(q, qd) {
            Some(s) => y.copy_from_slice(s.y.as_slice()),
            None => y.fill(f64::NAN),
        }
    }
    fn linear_terms(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
        Some((&self.k, &self.d))
    }
}
