//! Codegen stage, continuous links: the module of a single flexible link on a rotor,
//! discretised by `ritz(degree = D)`, `ritz(shapes = [...])` or `elements(N)` (the symbolic
//! matrices of [`crate::continuous::linear_continuous`]) or by `modes(N)` (numbers of the
//! runtime's assumed modes at the parameter values).
//!
//! These models are linear: M q̈ + D q̇ + K q + g = B u, y = Cq q + Cv q̇, with M constant,
//! h = 0 and g the (constant) gravity force. The generated module has the items of a lumped
//! one, with the same signatures (`mass_matrix(&p, &q)` ignores `q`), plus:
//! ```text
//!     pub const FLEXIBLE: usize                        // elastic coordinates, one ratio each
//!     pub type LinearModel = FixedLinearModel<DOF, NU, NY>
//!     pub fn modal_damping_ratios(&Params) -> SVector<FLEXIBLE>
//!     pub fn linear_model(&Params) -> Result<LinearModel, ModelError>   // cached per thread
//!     pub fn linear_model_uncached(&Params) -> Result<LinearModel, ModelError>
//!     ritz, elements: pub fn structural_damping_matrix(&Params)  // rotor friction (with modal damping)
//!     modes:          pub fn beam_params(&Params) -> BeamParams
//! ```
//!
//! # What is straight-line code and what calls the runtime
//! * ritz and elements: M, K, B, Cq, Cv, the rotor friction, the gravity force and the
//!   damping ratios are straight-line code from one sym tape each, symbolic in the
//!   parameters. Modal damping needs the flexible modes of (K, M) at the parameter values:
//!   `damping_matrix` calls `flexdyn::runtime::modal::modal_damping` (through
//!   `flexdyn::runtime::model::fixed_modal_damping`) on the generated M, K and rotor
//!   friction. Where non-polynomial shape functions were integrated by quadrature, those
//!   entries are numbers at the file's values, and the module and `Params` docs name the
//!   parameters that are frozen in them.
//! * modes(N): the shapes and frequencies are transcendental roots at the parameter values,
//!   so every matrix comes from `flexdyn::runtime::model::fixed_assumed_modes` (assumed
//!   modes and modal damping) with a `BeamParams` built by straight-line code from `Params`.
//!
//! # Caching
//! Both runtime calls are pure functions of the fields of `Params`. `linear_model` keeps its
//! last result in a thread-local cell keyed by the bit pattern of every field, so repeated
//! calls at the same parameters (a simulation calling `damping_matrix` at every step) cost a
//! comparison and a copy; any change of a field, or another thread, recomputes. No error is
//! cached, and the cell is only read and written through `Cell::get`/`set` (no borrow that
//! could fail, no lock that could be poisoned; `try_with` during thread teardown just skips
//! the cache).

use proc_macro2::{Ident, TokenStream};
use quote::quote;

use super::emit::index;
use super::{
    Args, Function, FunctionStats, Generated, Parts, column, doc_lines, emit_values, functions,
    module, params,
};
use crate::continuous::{BeamSignal, SingleLink, beam_values, linear_continuous, single_link};
use crate::diag::{Diagnostic, Diagnostics, SourceFile};
use crate::lower::{Bindings, lower};
use crate::model::{Discretization, Model, Quantity};
use crate::sym::Expr;

fn one(e: Diagnostic) -> Diagnostics {
    Diagnostics(vec![e])
}

/// A number as an expression: the shortest decimal that reads back as the same f64.
fn number(v: f64) -> Expr {
    Expr::decimal(&format!("{v:e}")).unwrap_or_default()
}

/// The damping ratio of each of the `flexible` modes, as expressions of the parameters: the
/// link's `modal_damping` values, the last one repeated, 0 when there are none (the rule of
/// `continuous::expand_ratios`). A value the symbolic layer refuses (an `if` written in
/// the list itself) is its number at the file's values.
fn ratios(model: &Model, given: &[Quantity], flexible: usize) -> Vec<Expr> {
    let lowered: Vec<Expr> = given
        .iter()
        .map(|q| lower(model, &q.expr, &Bindings::default()).unwrap_or_else(|_| number(q.value)))
        .collect();
    (0..flexible)
        .map(|k| {
            lowered
                .get(k)
                .or(lowered.last())
                .cloned()
                .unwrap_or_else(Expr::zero)
        })
        .collect()
}

/// y = Cq q + Cv q̇ as expressions of the coordinates and rates.
fn linear_outputs(cq: &[Vec<Expr>], cv: &[Vec<Expr>]) -> Vec<Expr> {
    cq.iter()
        .zip(cv)
        .map(|(a, b)| {
            let pos = a
                .iter()
                .enumerate()
                .filter(|(_, c)| !c.is_zero())
                .map(|(j, c)| c * Expr::coord(j as u32));
            let rate = b
                .iter()
                .enumerate()
                .filter(|(_, c)| !c.is_zero())
                .map(|(j, c)| c * Expr::rate(j as u32));
            Expr::sum(pos.chain(rate))
        })
        .collect()
}

/// `FLEXIBLE` and `LinearModel`.
fn consts(flexible: usize) -> TokenStream {
    let nf = index(flexible);
    quote! {
        /// Elastic coordinates: the number of flexible modes, one damping ratio each.
        pub const FLEXIBLE: usize = #nf;
        /// The linear model M q̈ + D q̇ + K q + g = B u, y = Cq q + Cv q̇ at given parameters.
        pub type LinearModel = ::flexdyn::runtime::model::FixedLinearModel<DOF, NU, NY>;
    }
}

fn ratio_function(zeta: Vec<Expr>) -> Function {
    Function {
        name: "modal_damping_ratios",
        doc: " ζ of each flexible mode, lowest frequency first: the link's `modal_damping`, \
              its last value repeated (0 without it)."
            .into(),
        args: Args::P,
        rows: quote!(FLEXIBLE),
        cols: quote!(1),
        entries: column(zeta),
    }
}

/// `linear_model`: `linear_model_uncached` behind a one-entry thread-local cache keyed by
/// the bits of every field (module docs).
fn cached_linear_model(model: &Model, param_names: &[Ident], cost: &str) -> TokenStream {
    let fields: Vec<&Ident> = model
        .params
        .iter()
        .zip(param_names)
        .filter(|(p, _)| params::is_independent(p))
        .map(|(_, n)| n)
        .collect();
    let nf = index(fields.len());
    let doc = doc_lines(&format!(
        " M, D, K, B, Cq, Cv and the gravity force g at `p`, from `linear_model_uncached`.\n\
         {cost}\n\
         The last result is kept per thread, keyed by the bit pattern of every field of\n\
         `Params`: a call with the same values returns a copy of it (no error is kept)."
    ));
    quote! {
        #doc
        pub fn linear_model(
            p: &Params,
        ) -> ::core::result::Result<LinearModel, ::flexdyn::runtime::model::ModelError> {
            type Entry = ::core::option::Option<([u64; #nf], LinearModel)>;
            ::std::thread_local! {
                static LAST: ::core::cell::Cell<Entry> = const { ::core::cell::Cell::new(None) };
            }
            let key: [u64; #nf] = [#(p.#fields.to_bits()),*];
            if let Ok(Some((k, m))) = LAST.try_with(::core::cell::Cell::get) {
                if k == key {
                    return Ok(m);
                }
            }
            let m = linear_model_uncached(p)?;
            let _ = LAST.try_with(|c| c.set(Some((key, m))));
            Ok(m)
        }
    }
}

/// `state_space` of a continuous link: from `linear_model`.
fn state_space() -> TokenStream {
    quote! {
        /// The linearisation about rest, x = [q, q̇]: A = [[0, I], [−M⁻¹K, −M⁻¹D]],
        /// B = [0; M⁻¹B], C = [Cq, Cv], D = 0, from `linear_model` (and so cached as it is).
        /// Fails when `linear_model` does, when M is not positive definite, or when gravity
        /// holds the rest position out of equilibrium.
        pub fn state_space(
            p: &Params,
        ) -> ::core::result::Result<StateSpace, ::flexdyn::runtime::model::ModelError> {
            linear_model(p)?.state_space()
        }
    }
}

/// A function returning one field of `linear_model(p)`, NaN where that fails.
fn from_linear_model(
    name: &str,
    doc: &str,
    args: Args,
    ty: TokenStream,
    value: TokenStream,
) -> TokenStream {
    let name = quote::format_ident!("{}", name);
    let doc = doc_lines(doc);
    let args = super::arg_list(args);
    quote! {
        #doc
        #[must_use]
        pub fn #name(p: &Params, #args) -> #ty {
            match linear_model(p) {
                Ok(m) => #value,
                Err(_) => #ty::from_element(f64::NAN),
            }
        }
    }
}

fn dof_matrix() -> TokenStream {
    quote!(::flexdyn::nalgebra::SMatrix::<f64, DOF, DOF>)
}

/// `ritz(degree = D)`, `ritz(shapes = [...])`, `elements(N)`.
pub(super) fn ritz_or_elements(
    model: &Model,
    source: &SourceFile,
    param_names: &[Ident],
) -> Result<Generated, Diagnostics> {
    let c = linear_continuous(model).map_err(one)?;
    let sl = single_link(model).map_err(one)?;
    let link = &model.links[sl.link];
    let n = c.coords.len();
    let flexible = n - 1;
    let zeta = ratios(model, &link.modal_damping, flexible);
    let modal = zeta.iter().any(|z| !z.is_zero());
    let lin = &c.linear;
    let zeros = |r: usize, k: usize| vec![vec![Expr::zero(); k]; r];
    let dof = quote!(DOF);
    let (nu, ny, one_col) = (quote!(NU), quote!(NY), quote!(1));
    let list = vec![
        Function {
            name: "mass_matrix",
            doc: " M: constant (the model is linear); `q` is not read.".into(),
            args: Args::PQ,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: lin.mass.clone(),
        },
        Function {
            name: "h",
            doc: " h = 0: the linear model has no Coriolis or centrifugal terms.".into(),
            args: Args::PQQD,
            rows: dof.clone(),
            cols: one_col.clone(),
            entries: zeros(n, 1),
        },
        Function {
            name: "gravity",
            doc: " ∂V_g/∂q: constant, V_g is linear in the coordinates (zero without \
                  `gravity`); `q` is not read."
                .into(),
            args: Args::PQ,
            rows: dof.clone(),
            cols: one_col.clone(),
            entries: column(c.gravity_at_rest.clone()),
        },
        Function {
            name: "stiffness_matrix",
            doc: " K: ∫EI φⱼ''φₖ'' on the elastic coordinates, zero on the rotor angle.".into(),
            args: Args::P,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: lin.stiffness.clone(),
        },
        Function {
            name: "gravity_stiffness_matrix",
            doc: " Zero: gravity's potential is linear in the coordinates.".into(),
            args: Args::P,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: zeros(n, n),
        },
        Function {
            name: if modal {
                "structural_damping_matrix"
            } else {
                "damping_matrix"
            },
            doc: if modal {
                " The rotor's viscous friction (n²·cr on the rotor angle): D before modal \
                  damping."
            } else {
                " D: the rotor's viscous friction (n²·cr on the rotor angle); the file gives \
                  no modal damping."
            }
            .into(),
            args: Args::P,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: lin.damping.clone(),
        },
        ratio_function(zeta),
        Function {
            name: "input_matrix",
            doc: " B: column j is the generalised force of input j per unit (n on the rotor \
                  angle)."
                .into(),
            args: Args::P,
            rows: dof.clone(),
            cols: nu,
            entries: lin.input.clone(),
        },
        Function {
            name: "output_position_matrix",
            doc: " Cq: the outputs' dependence on q (y = Cq q + Cv q̇).".into(),
            args: Args::P,
            rows: ny.clone(),
            cols: dof.clone(),
            entries: lin.cq.clone(),
        },
        Function {
            name: "output_rate_matrix",
            doc: " Cv: the outputs' dependence on q̇ (`.rate` outputs).".into(),
            args: Args::P,
            rows: ny.clone(),
            cols: dof.clone(),
            entries: lin.cv.clone(),
        },
        Function {
            name: "outputs",
            doc: " y = Cq q + Cv q̇: the model is linear (a tip position is l θ + Σ φₖ(l) qₖ)."
                .into(),
            args: Args::PQQD,
            rows: ny,
            cols: one_col,
            entries: column(linear_outputs(&lin.cq, &lin.cv)),
        },
    ];
    let mut code = TokenStream::new();
    let mut stats = Vec::new();
    functions(&list, model, &c.coords, param_names, &mut code, &mut stats)?;

    let damping = if modal {
        code.extend(from_linear_model(
            "damping_matrix",
            " D: `structural_damping_matrix` plus modal damping, M Φ diag(2ζₖωₖ) Φᵀ M over the\n\
             flexible modes Φ of (K, M) with the ratios of `modal_damping_ratios`: from\n\
             `linear_model` (an eigen-decomposition when `p` changes). NaN where that fails.",
            Args::P,
            dof_matrix(),
            quote!(m.D),
        ));
        quote! {
            ::flexdyn::runtime::model::fixed_modal_damping(
                &M,
                &K,
                &structural_damping_matrix(p),
                modal_damping_ratios(p).as_slice(),
            )?
        }
    } else {
        quote!(damping_matrix(p))
    };
    let uncached_doc = doc_lines(if modal {
        " `linear_model` without the cache: the straight-line functions, and modal damping\n\
         through `flexdyn::runtime::model::fixed_modal_damping` (which fails when M is\n\
         not positive definite or K has a negative eigenvalue)."
    } else {
        " `linear_model` without the cache: the straight-line functions (the file gives no\n\
         modal damping, so this cannot fail)."
    });
    code.extend(quote! {
        #uncached_doc
        pub fn linear_model_uncached(
            p: &Params,
        ) -> ::core::result::Result<LinearModel, ::flexdyn::runtime::model::ModelError> {
            let q0 = ::flexdyn::nalgebra::SVector::<f64, DOF>::zeros();
            let M = mass_matrix(p, &q0);
            let K = stiffness_matrix(p);
            let D = #damping;
            Ok(LinearModel {
                M,
                D,
                K,
                B: input_matrix(p),
                Cq: output_position_matrix(p),
                Cv: output_rate_matrix(p),
                g: gravity(p, &q0),
            })
        }
    });
    let cost = if modal {
        format!(
            "Cost: the straight-line functions and the modal damping, two symmetric\n\
             eigen-decompositions of {flexible}×{flexible} matrices."
        )
    } else {
        "Cost: the straight-line functions (there is no modal damping to compute).".into()
    };
    code.extend(cached_linear_model(model, param_names, &cost));

    let mut doc = format!(
        "The linear equations of motion of `{}` ({}, {}), generated by flexdyn:\n\
         M q̈ + D q̇ + K q + gravity = B u, y = Cq q + Cv q̇ (a continuous link: M is constant\n\
         and h = 0; `mass_matrix` and `h` take q and q̇ only to share the lumped signatures).\n\
         M, K, B, Cq, Cv and the rotor friction are straight-line code in the parameters.\n",
        model.name,
        source.name,
        link.method.label()
    );
    if modal {
        doc.push_str(
            "D adds modal damping to the flexible modes of (K, M) through\n\
             `flexdyn::runtime::modal::modal_damping`, at the parameter values; `linear_model`\n\
             computes every matrix at once and keeps the last result per thread.\n",
        );
    }
    let mut frozen = Vec::new();
    if let Some(q) = &c.quadrature {
        let names: Vec<String> = q
            .frozen
            .iter()
            .map(|&i| format!("`{}`", model.params[i].name))
            .collect();
        doc.push_str(&format!(
            "Some shape functions are not polynomials: the integrals that involve them (∫ρxφ,\n\
             ∫ρφⱼφₖ, ∫EIφⱼ''φₖ'', φ(l), φ'(l)) are Gauss–Legendre sums ({} panels of {} points,\n\
             estimated relative error {:.1e}) at the file's values of {}. Frozen: those\n\
             entries do not follow changes of these fields; the other entries, and the factors\n\
             ρ, EI, the payload, the rotor and the gear, stay symbolic.\n",
            q.panels,
            q.points,
            q.error_estimate,
            if names.is_empty() {
                "no parameter".to_string()
            } else {
                names.join(", ")
            }
        ));
        frozen = q.frozen.clone();
    }
    // What the ritz coordinates are amplitudes of (`dsl::continuous::poly::ritz_basis`).
    if let Discretization::RitzDegree {
        moment_free_tip, ..
    } = &link.method
    {
        doc.push_str(if *moment_free_tip {
            "The elastic coordinates q1, q2, … are the amplitudes of the polynomials φ₀, φ₁, … of\n\
             ξ = x/l with φₙ(0) = φₙ'(0) = 0, φₙ''(ξ) = (1 − ξ)·P_n^{(2,0)}(2ξ − 1): w''(l) = 0.\n"
        } else {
            "The elastic coordinates q1, q2, … are the amplitudes of the polynomials φ₀, φ₁, … of\n\
             ξ = x/l with φₙ(0) = φₙ'(0) = 0, φₙ''(ξ) = Pₙ(2ξ − 1) (Legendre).\n"
        });
    }
    doc.push_str(&format!("Coordinates: {}.", c.coords.join(", ")));
    let tokens = module(
        model,
        source,
        param_names,
        Parts {
            doc,
            coords: c.coords.clone(),
            inputs: c.inputs.clone(),
            outputs: c.output_names.clone(),
            consts: consts(flexible),
            code,
            state_space: state_space(),
            frozen,
            trait_items: TokenStream::new(),
        },
    );
    Ok(Generated { tokens, stats })
}

/// n²·Ir, n²·cr, ρ, l, EI, mc, Jc, n and g as expressions of the parameters, exactly as
/// [`crate::continuous`] forms them (its own `symbols`, so the two cannot drift apart).
fn beam_symbols(model: &Model, sl: SingleLink) -> Result<[Expr; 9], Diagnostic> {
    let s = crate::continuous::symbols(model, sl)?;
    Ok([s.ir, s.cr, s.rho, s.l, s.ei, s.mc, s.jc, s.gear, s.g])
}

/// `modes(N)`.
pub(super) fn modes(
    model: &Model,
    source: &SourceFile,
    param_names: &[Ident],
    n: usize,
) -> Result<Generated, Diagnostics> {
    let bv = beam_values(model).map_err(one)?;
    let sl = single_link(model).map_err(one)?;
    let link = &model.links[sl.link];
    let sym = beam_symbols(model, sl).map_err(one)?;
    let mut coords = vec![format!("{}.rigid", link.name)];
    coords.extend((1..=n).map(|k| format!("{}.mode{k}", link.name)));
    let zeta = ratios(model, &link.modal_damping, n);

    let mut code = TokenStream::new();
    let mut stats = Vec::new();
    functions(
        &[ratio_function(zeta)],
        model,
        &coords,
        param_names,
        &mut code,
        &mut stats,
    )?;
    let beam = emit_values(
        "beam_params",
        &sym[..8],
        Args::P,
        model,
        &coords,
        param_names,
    )
    .map_err(one)?;
    let (body, v) = (&beam.body, &beam.values);
    let (ir, cr, rho, l, ei, mc, jc, gear) =
        (&v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]);
    code.extend(quote! {
        /// The numbers the assumed modes are computed from: ir = n²·Ir and cr = n²·cr (rotor
        /// inertia and friction seen by the link), ρ = mass / length, l, EI, the payload's
        /// mc and Jc, and the gear ratio n.
        #[must_use]
        pub fn beam_params(p: &Params) -> ::flexdyn::runtime::modal::BeamParams {
            #body
            ::flexdyn::runtime::modal::BeamParams {
                ir: #ir,
                cr: #cr,
                rho: #rho,
                l: #l,
                ei: #ei,
                mc: #mc,
                jc: #jc,
                gear: #gear,
            }
        }
    });
    stats.push(FunctionStats {
        name: "beam_params".into(),
        ops: beam.ops,
    });
    let g = emit_values(
        "linear_model_uncached",
        &sym[8..],
        Args::P,
        model,
        &coords,
        param_names,
    )
    .map_err(one)?;
    let (g_body, g_value) = (&g.body, &g.values[0]);
    let signals = bv.outputs.iter().map(|(s, rate)| {
        let s = match s {
            BeamSignal::RotorAngle => quote!(RotorAngle),
            BeamSignal::TipPosition => quote!(TipPosition),
            BeamSignal::TipSlope => quote!(TipSlope),
        };
        quote!((::flexdyn::runtime::modal::ModalOutput::#s, #rate))
    });
    code.extend(quote! {
        /// `linear_model` without the cache: the exact flexible modes at `beam_params(p)`
        /// (transcendental roots), the assumed-modes matrices and modal damping, through
        /// `flexdyn::runtime::model::fixed_assumed_modes`. Fails for parameters that are
        /// not physical (a mass or stiffness that is not positive, say).
        pub fn linear_model_uncached(
            p: &Params,
        ) -> ::core::result::Result<LinearModel, ::flexdyn::runtime::model::ModelError> {
            const SIGNALS: [(::flexdyn::runtime::modal::ModalOutput, bool); NY] = [#(#signals),*];
            #g_body
            ::flexdyn::runtime::model::fixed_assumed_modes::<DOF, NU, NY>(
                &beam_params(p),
                #g_value,
                &SIGNALS,
                modal_damping_ratios(p).as_slice(),
            )
        }
    });
    stats.push(FunctionStats {
        name: "linear_model_uncached".into(),
        ops: g.ops,
    });
    code.extend(cached_linear_model(
        model,
        param_names,
        &format!(
            "Cost: the roots of {n} transcendental equations, the mode data and the modal\n\
             damping (about 10 µs for 3 modes, 30 µs for 10, in a release build)."
        ),
    ));
    let dofv = quote!(::flexdyn::nalgebra::SVector::<f64, DOF>);
    let items = [
        (
            "mass_matrix",
            " M = I_T·I (the modes are normalised to the total inertia I_T); `q` is not read.\n\
             From `linear_model`, NaN where that fails.",
            Args::PQ,
            dof_matrix(),
            quote!(m.M),
        ),
        (
            "gravity",
            " ∂V_g/∂q: constant, g(ρl²/2 + mc l) on the rigid mode and g(ρ∫yₖ + mc yₖ(l)) on\n\
             mode k (zero without `gravity`); `q` is not read. NaN where `linear_model` fails.",
            Args::PQ,
            dofv.clone(),
            quote!(m.g),
        ),
        (
            "stiffness_matrix",
            " K = diag(I_T ωₖ²), 0 for the rigid mode. From `linear_model`, NaN where that fails.",
            Args::P,
            dof_matrix(),
            quote!(m.K),
        ),
        (
            "damping_matrix",
            " D: the rotor's friction in modal coordinates, cr θⱼθₖ (θₖ the hub slope of mode k),\n\
             plus modal damping M Φ diag(2ζₖωₖ) Φᵀ M with the ratios of `modal_damping_ratios`.\n\
             From `linear_model`, NaN where that fails.",
            Args::P,
            dof_matrix(),
            quote!(m.D),
        ),
        (
            "input_matrix",
            " B: n θₖ in every column (each input drives the one actuator). From\n\
             `linear_model`, NaN where that fails.",
            Args::P,
            quote!(::flexdyn::nalgebra::SMatrix::<f64, DOF, NU>),
            quote!(m.B),
        ),
        (
            "output_position_matrix",
            " Cq: rotor angle Σ θₖηₖ, tip position Σ yₖ(l)ηₖ, tip slope Σ yₖ'(l)ηₖ. From\n\
             `linear_model`, NaN where that fails.",
            Args::P,
            quote!(::flexdyn::nalgebra::SMatrix::<f64, NY, DOF>),
            quote!(m.Cq),
        ),
        (
            "output_rate_matrix",
            " Cv: the same rows for `.rate` outputs. From `linear_model`, NaN where that fails.",
            Args::P,
            quote!(::flexdyn::nalgebra::SMatrix::<f64, NY, DOF>),
            quote!(m.Cv),
        ),
        (
            "outputs",
            " y = Cq q + Cv q̇: the model is linear. NaN where `linear_model` fails.",
            Args::PQQD,
            quote!(::flexdyn::nalgebra::SVector::<f64, NY>),
            quote!(m.Cq * q + m.Cv * qd),
        ),
    ];
    for (name, doc, args, ty, value) in items {
        code.extend(from_linear_model(name, doc, args, ty, value));
    }
    code.extend(quote! {
        /// h = 0: the linear model has no Coriolis or centrifugal terms.
        #[must_use]
        pub fn h(
            p: &Params,
            q: &::flexdyn::nalgebra::SVector<f64, DOF>,
            qd: &::flexdyn::nalgebra::SVector<f64, DOF>,
        ) -> ::flexdyn::nalgebra::SVector<f64, DOF> {
            ::flexdyn::nalgebra::SVector::<f64, DOF>::zeros()
        }
        /// Zero: gravity's potential is linear in the modal coordinates.
        #[must_use]
        pub fn gravity_stiffness_matrix(p: &Params) -> ::flexdyn::nalgebra::SMatrix<f64, DOF, DOF> {
            ::flexdyn::nalgebra::SMatrix::<f64, DOF, DOF>::zeros()
        }
    });
    let doc = format!(
        "The linear equations of motion of `{}` ({}, {}), generated by flexdyn:\n\
         M q̈ + D q̇ + K q + gravity = B u, y = Cq q + Cv q̇ (assumed modes: M is constant\n\
         and h = 0; `mass_matrix` and `h` take q and q̇ only to share the lumped signatures).\n\
         The coordinates are the amplitudes of the rigid mode y₀ = x and of the first {n}\n\
         exact modes of the hub–beam–payload system, normalised to the total inertia I_T.\n\
         The modes are roots of transcendental equations at the parameter values: every\n\
         matrix comes from `linear_model`, which builds `beam_params(&p)` (straight-line code)\n\
         and calls `flexdyn::runtime::model::fixed_assumed_modes`, about 10 µs for 3 modes;\n\
         it keeps the last result per thread, so calls at unchanged parameters cost a copy.\n\
         Coordinates: {}.",
        model.name,
        source.name,
        link.method.label(),
        coords.join(", ")
    );
    let tokens = module(
        model,
        source,
        param_names,
        Parts {
            doc,
            inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
            outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
            coords,
            consts: consts(n),
            code,
            state_space: state_space(),
            frozen: Vec::new(),
            trait_items: TokenStream::new(),
        },
    );
    Ok(Generated { tokens, stats })
}
