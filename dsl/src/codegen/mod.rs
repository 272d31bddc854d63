//! Codegen stage of the pipeline: the derived equations of motion as Rust source. The
//! `model!` macro is a thin shim over [`generate`], and `flexdyn codegen` prints
//! [`generate_pretty`], so both show the same code.
//!
//! The generated module, for a model `arm`:
//! ```text
//! pub mod arm {
//!     pub const NAME, DOF, NU, NY, NX; COORDINATES, INPUTS, OUTPUTS
//!     pub struct Params { one f64 per independent parameter }   // + Default, + derived methods
//!     pub fn mass_matrix(&Params, &q) -> SMatrix<DOF, DOF>        // M(q), full and nonlinear
//!     pub fn h(&Params, &q, &qd) -> SVector<DOF>                  // Coriolis and centrifugal
//!     pub fn gravity(&Params, &q) -> SVector<DOF>                 // ∂V_g/∂q
//!     pub fn stiffness_matrix, damping_matrix, gravity_stiffness_matrix (&Params)
//!     pub fn input_matrix(&Params) -> SMatrix<DOF, NU>
//!     pub fn output_position_matrix, output_rate_matrix (&Params) -> SMatrix<NY, DOF>
//!     pub fn outputs(&Params, &q, &qd) -> SVector<NY>            // y(q, q̇), nonlinear
//!     pub fn state_space(&Params) -> Result<StateSpace, ModelError>
//!     impl flexdyn::runtime::model::MechanicalModel for Params
//! }
//! ```
//! M(q) q̈ + h(q, q̇) + D q̇ + K q + gravity(q) = B u. Every function is straight-line code
//! from one sym tape (`let tN = …;`, common subexpressions shared).
//!
//! That is the module of a chain of lumped and rigid links (from [`crate::derive`]). A single
//! continuous link (`ritz`, `elements`, `modes`; `codegen/continuous.rs`) gets the same items — the
//! model is linear there, M constant and h = 0 — plus `FLEXIBLE`, `modal_damping_ratios`,
//! `LinearModel` and `linear_model(&Params)`, which assembles every matrix at once with the
//! runtime's modal damping (and, for `modes(N)`, the runtime's assumed modes). A chain of
//! several links with a continuous one (`codegen/chain.rs`) gets the same items too, the
//! numbers from the command line's floating-frame assembly at run time.

mod chain;
mod continuous;
mod emit;
mod experiment;
mod params;

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use crate::derive::derive;
use crate::diag::{Diagnostic, Diagnostics, SourceFile, Span};
use crate::model::{Discretization, Model};
use crate::sym::{Expr, Var};
use emit::{Load, Spelling, index, straight_line};

/// The generated code and what it costs.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The generated module, to be spliced into the caller's crate.
    pub tokens: TokenStream,
    /// Operation count of every generated function, in the order they appear.
    pub stats: Vec<FunctionStats>,
}

/// Arithmetic operations and elementary-function calls in one generated function.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FunctionStats {
    /// The generated function's name.
    pub name: String,
    /// Its count of arithmetic operations and elementary-function calls.
    pub ops: usize,
}

/// The module for `model` (see the module docs). `source` names the file in the generated
/// documentation and in diagnostics.
pub fn generate(model: &Model, source: &SourceFile) -> Result<TokenStream, Diagnostics> {
    generate_with_stats(model, source).map(|g| g.tokens)
}

/// [`generate`], printed by prettyplease.
pub fn generate_pretty(model: &Model, source: &SourceFile) -> Result<String, Diagnostics> {
    let tokens = generate(model, source)?;
    pretty(&tokens).map_err(|e| {
        Diagnostics(vec![Diagnostic::error(
            Span::default(),
            format!("internal error: the generated code does not parse: {e}"),
            "while generating code for this model",
        )])
    })
}

/// Format generated tokens as a Rust file.
pub fn pretty(tokens: &TokenStream) -> Result<String, syn::Error> {
    syn::parse2::<syn::File>(tokens.clone()).map(|f| prettyplease::unparse(&f))
}

/// Degrees of freedom beyond which generated code stops being the compact thing it is for:
/// M alone has DOF² entries, returned on the stack.
pub const MAX_DOF: usize = 64;

/// Models too large to generate, as a located error. (Which methods and chains can be
/// generated is decided by the derivations: each refuses what it cannot handle with a
/// located error of its own.)
fn too_large(model: &Model) -> Diagnostics {
    let mut d = Diagnostics::default();
    let dof = model.dof();
    if dof > MAX_DOF {
        let span = model
            .links
            .iter()
            .max_by_key(|l| l.method.dof())
            .map_or_else(Span::default, |l| l.span);
        d.push(
            Diagnostic::error(
                span,
                format!(
                    "code generation is limited to {MAX_DOF} degrees of freedom; this model has {dof}"
                ),
                "this link contributes the most",
            )
            .with_help("use fewer joints, elements or modes for generated code, or analyse the model with the `flexdyn` command"),
        );
    }
    d
}

/// What the arguments of one generated function are.
#[derive(Clone, Copy)]
struct Args {
    q: bool,
    qd: bool,
}

impl Args {
    /// `(p)`.
    const P: Args = Args {
        q: false,
        qd: false,
    };
    /// `(p, q)`.
    const PQ: Args = Args { q: true, qd: false };
    /// `(p, q, qd)`.
    const PQQD: Args = Args { q: true, qd: true };
}

struct Names<'a> {
    model: &'a Model,
    params: &'a [Ident],
    args: Args,
}

impl Spelling for Names<'_> {
    fn load(&self, v: Var) -> Option<Load> {
        match v {
            Var::Param(i) => {
                let i = i as usize;
                let name = self.params.get(i)?;
                Some(if params::is_independent(self.model.params.get(i)?) {
                    Load::Inline(quote!(p.#name))
                } else {
                    Load::Bound(quote!(p.#name()))
                })
            }
            Var::Coord(i) if self.args.q => {
                let i = index(i as usize);
                Some(Load::Inline(quote!(q[#i])))
            }
            Var::Rate(i) if self.args.qd => {
                let i = index(i as usize);
                Some(Load::Inline(quote!(qd[#i])))
            }
            _ => None,
        }
    }
}

/// One generated function returning a matrix (a vector is one column).
struct Function {
    name: &'static str,
    doc: String,
    args: Args,
    rows: TokenStream,
    cols: TokenStream,
    /// Row-major entries.
    entries: Vec<Vec<Expr>>,
}

fn var_text(model: &Model, coords: &[String], v: Var) -> String {
    let coord = |i: u32| coords.get(i as usize).map_or("?", String::as_str);
    match v {
        Var::Param(i) => model
            .params
            .get(i as usize)
            .map_or_else(|| format!("parameter {i}"), |p| format!("`{}`", p.name)),
        Var::Coord(i) => format!("the coordinate q[{i}] ({})", coord(i)),
        Var::Rate(i) => format!("the rate qd[{i}] ({})", coord(i)),
        Var::Time => "time `t`".into(),
    }
}

/// Straight-line code for `exprs` in a function with arguments `args`; an expression that
/// reads a variable the function has no argument for is an internal error naming it.
fn emit_values(
    name: &str,
    exprs: &[Expr],
    args: Args,
    model: &Model,
    coords: &[String],
    param_names: &[Ident],
) -> Result<emit::Emitted, Diagnostic> {
    let names = Names {
        model,
        params: param_names,
        args,
    };
    straight_line(exprs, &names).map_err(|v| {
        Diagnostic::error(
            Span::default(),
            format!(
                "internal error: `{name}` would read {}, which it has no argument for",
                var_text(model, coords, v)
            ),
            "while generating code for this model",
        )
    })
}

/// The `q` and `qd` parameters of a generated function.
fn arg_list(args: Args) -> TokenStream {
    let q = args
        .q
        .then(|| quote!(q: &::flexdyn::nalgebra::SVector<f64, DOF>,));
    let qd = args
        .qd
        .then(|| quote!(qd: &::flexdyn::nalgebra::SVector<f64, DOF>,));
    quote!(#q #qd)
}

fn function(
    f: &Function,
    model: &Model,
    coords: &[String],
    param_names: &[Ident],
) -> Result<(TokenStream, usize), Diagnostic> {
    let flat: Vec<Expr> = f.entries.iter().flatten().cloned().collect();
    let code = emit_values(f.name, &flat, f.args, model, coords, param_names)?;
    let cols_n = f.entries.first().map_or(0, Vec::len);
    let vector = f.cols.to_string() == "1";
    let mut sets = TokenStream::new();
    for (k, e) in flat.iter().enumerate() {
        if e.is_zero() {
            continue;
        }
        let value = &code.values[k];
        sets.extend(if vector {
            let i = index(k);
            quote!(m[#i] = #value;)
        } else {
            let (i, j) = (index(k / cols_n.max(1)), index(k % cols_n.max(1)));
            quote!(m[(#i, #j)] = #value;)
        });
    }
    let (rows, cols) = (&f.rows, &f.cols);
    let ty = if vector {
        quote!(::flexdyn::nalgebra::SVector::<f64, #rows>)
    } else {
        quote!(::flexdyn::nalgebra::SMatrix::<f64, #rows, #cols>)
    };
    let body = &code.body;
    let fill = if sets.is_empty() {
        quote!(#ty::zeros())
    } else {
        quote! {
            let mut m = #ty::zeros();
            #sets
            m
        }
    };
    let name = format_ident!("{}", f.name);
    let doc = doc_lines(&f.doc);
    let args = arg_list(f.args);
    let tokens = quote! {
        #doc
        #[must_use]
        pub fn #name(p: &Params, #args) -> #ty {
            #body
            #fill
        }
    };
    Ok((tokens, code.ops))
}

/// Emit every function of the list, collecting the errors of all of them.
fn functions(
    list: &[Function],
    model: &Model,
    coords: &[String],
    param_names: &[Ident],
    code: &mut TokenStream,
    stats: &mut Vec<FunctionStats>,
) -> Result<(), Diagnostics> {
    let mut errors = Diagnostics::default();
    for f in list {
        match function(f, model, coords, param_names) {
            Ok((tokens, ops)) => {
                code.extend(tokens);
                stats.push(FunctionStats {
                    name: f.name.to_string(),
                    ops,
                });
            }
            Err(e) => errors.push(e),
        }
    }
    if errors.has_errors() {
        Err(errors)
    } else {
        Ok(())
    }
}

/// `#[doc]` attributes, one per line, so that the code prints as `///` comments.
pub(crate) fn doc_lines(text: &str) -> TokenStream {
    text.lines()
        .map(|l| {
            let l = format!(" {}", l.trim_start());
            quote!(#[doc = #l])
        })
        .collect()
}

fn column(v: Vec<Expr>) -> Vec<Vec<Expr>> {
    v.into_iter().map(|e| vec![e]).collect()
}

fn sub(a: &[Vec<Expr>], b: &[Vec<Expr>]) -> Vec<Vec<Expr>> {
    a.iter()
        .zip(b)
        .map(|(ra, rb)| ra.iter().zip(rb).map(|(x, y)| x - y).collect())
        .collect()
}

fn str_array(items: &[String]) -> TokenStream {
    quote!([#(#items),*])
}

/// `state_space(&p)` from the module's own `mass_matrix`, `damping_matrix`, … at rest, its doc
/// saying when it `fails`; `first` runs before (a check that returns early with an error).
fn state_space_of_functions(fails: &str, first: TokenStream) -> TokenStream {
    let doc = doc_lines(&format!(
        "The linearisation about rest, x = [q, q̇]: A = [[0, I], [−M⁻¹K, −M⁻¹D]],\n\
         B = [0; M⁻¹B], C = [Cq, Cv], D = 0, with K including gravity's stiffness.\n{fails}"
    ));
    quote! {
        #doc
        pub fn state_space(
            p: &Params,
        ) -> ::core::result::Result<StateSpace, ::flexdyn::runtime::model::ModelError> {
            #first
            let q0 = ::flexdyn::nalgebra::SVector::<f64, DOF>::zeros();
            ::flexdyn::runtime::model::fixed_state_space(
                &mass_matrix(p, &q0),
                &damping_matrix(p),
                &(stiffness_matrix(p) + gravity_stiffness_matrix(p)),
                &input_matrix(p),
                &output_position_matrix(p),
                &output_rate_matrix(p),
                &gravity(p, &q0),
            )
        }
    }
}

/// What differs between the modules of the derivations; [`module`] wraps it in the items
/// every generated module has.
struct Parts {
    /// The module's doc comment (plain text, one line per `///`).
    doc: String,
    coords: Vec<String>,
    inputs: Vec<String>,
    outputs: Vec<String>,
    /// Items between the constants and `Params` (extra constants).
    consts: TokenStream,
    /// The generated functions.
    code: TokenStream,
    /// The `state_space` function with its doc comment.
    state_space: TokenStream,
    /// Parameters whose file values some entries bake in (documented on their fields).
    frozen: Vec<usize>,
    /// Extra items of the `MechanicalModel` impl (methods whose defaults do not fit).
    trait_items: TokenStream,
}

/// The module: constants, `Params`, the functions, `state_space` and the trait impl.
fn module(model: &Model, source: &SourceFile, param_names: &[Ident], parts: Parts) -> TokenStream {
    let mut taken = std::collections::HashSet::new();
    let module = params::ident(&model.name, &mut taken);
    let n = index(parts.coords.len());
    let (n_u, n_y) = (index(parts.inputs.len()), index(parts.outputs.len()));
    let n_x = index(2 * parts.coords.len());
    let params = params::params(model, source, param_names, &parts.frozen);
    let (coords, inputs, outputs) = (
        str_array(&parts.coords),
        str_array(&parts.inputs),
        str_array(&parts.outputs),
    );
    let name = &model.name;
    let module_doc = doc_lines(&parts.doc);
    let doc_coords = format!(
        " Generalised coordinates, in the order of `q`: {}.",
        parts.coords.join(", ")
    );
    let (consts, code, state_space) = (&parts.consts, &parts.code, &parts.state_space);
    let trait_items = &parts.trait_items;
    let experiments = experiment::experiments(model, param_names);
    let linear_by_default = model.linear_by_default();
    quote! {
        #module_doc
        #[allow(
            non_snake_case,
            non_upper_case_globals,
            unused_variables,
            unused_mut,
            unused_parens,
            clippy::all,
            clippy::pedantic,
            clippy::nursery
        )]
        pub mod #module {
            /// The model's name in its file.
            pub const NAME: &str = #name;
            /// Degrees of freedom: the length of `q`.
            pub const DOF: usize = #n;
            /// Number of inputs (columns of `input_matrix`).
            pub const NU: usize = #n_u;
            /// Number of outputs (rows of the output matrices).
            pub const NY: usize = #n_y;
            /// States of the linearised model, x = [q, q̇].
            pub const NX: usize = #n_x;
            #[doc = #doc_coords]
            pub const COORDINATES: [&str; DOF] = #coords;
            /// Input names, in the order of the columns of `input_matrix`.
            pub const INPUTS: [&str; NU] = #inputs;
            /// Output names, in the order of the rows of the output matrices.
            pub const OUTPUTS: [&str; NY] = #outputs;
            /// Whether `flexdyn simulate` runs this model linearised by default (one
            /// actuator, no dry friction, no gravity), as `run_generated` should.
            pub const LINEAR_BY_DEFAULT: bool = #linear_by_default;
            #consts

            #params

            #code

            /// The linearised model about rest as matrices of fixed size.
            pub type StateSpace = ::flexdyn::runtime::model::FixedStateSpace<NX, NU, NY>;

            #state_space

            #experiments

            const _: () = {
                use ::flexdyn::nalgebra::{DMatrix, DVector, SMatrix, SVector};

                /// A slice as a coordinate vector; a missing entry reads as NaN, so a slice
                /// of the wrong length shows in the result instead of panicking.
                fn vector(x: &[f64]) -> SVector<f64, DOF> {
                    SVector::from_fn(|i, _| x.get(i).copied().unwrap_or(f64::NAN))
                }

                fn dynamic<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
                    DMatrix::from_column_slice(R, C, m.as_slice())
                }

                fn column<const R: usize>(v: &SVector<f64, R>) -> DVector<f64> {
                    DVector::from_column_slice(v.as_slice())
                }

                impl ::flexdyn::runtime::model::MechanicalModel for Params {
                    fn name(&self) -> &str { NAME }
                    fn dof(&self) -> usize { DOF }
                    fn coordinates(&self) -> &[&str] { &COORDINATES }
                    fn inputs(&self) -> &[&str] { &INPUTS }
                    fn outputs(&self) -> &[&str] { &OUTPUTS }
                    fn mass(&self, q: &[f64]) -> DMatrix<f64> {
                        dynamic(&mass_matrix(self, &vector(q)))
                    }
                    fn velocity_terms(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
                        column(&h(self, &vector(q), &vector(qd)))
                    }
                    fn gravity(&self, q: &[f64]) -> DVector<f64> {
                        column(&gravity(self, &vector(q)))
                    }
                    fn stiffness(&self) -> DMatrix<f64> { dynamic(&stiffness_matrix(self)) }
                    fn gravity_stiffness(&self) -> DMatrix<f64> {
                        dynamic(&gravity_stiffness_matrix(self))
                    }
                    fn damping(&self) -> DMatrix<f64> { dynamic(&damping_matrix(self)) }
                    fn input(&self) -> DMatrix<f64> { dynamic(&input_matrix(self)) }
                    fn output_position(&self) -> DMatrix<f64> {
                        dynamic(&output_position_matrix(self))
                    }
                    fn output_rate(&self) -> DMatrix<f64> { dynamic(&output_rate_matrix(self)) }
                    fn output(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
                        column(&outputs(self, &vector(q), &vector(qd)))
                    }
                    #trait_items
                }
            };
        }
    }
}

/// [`generate`] with the operation count of each function.
pub fn generate_with_stats(model: &Model, source: &SourceFile) -> Result<Generated, Diagnostics> {
    let bad = too_large(model);
    if bad.has_errors() {
        return Err(bad);
    }
    let param_names = params::param_idents(model);
    // The same dispatch as the command line's (`flexdyn::pipeline::linear_model`): the first
    // link that is neither lumped nor rigid decides.
    let method = model
        .links
        .iter()
        .map(|l| &l.method)
        .find(|m| !matches!(m, Discretization::Rigid | Discretization::Lumped { .. }));
    if model.is_continuous_chain() {
        return chain::chain(model, source, &param_names);
    }
    match method {
        None => lumped(model, source, &param_names),
        Some(Discretization::Modes(n)) => continuous::modes(model, source, &param_names, *n),
        Some(_) => continuous::ritz_or_elements(model, source, &param_names),
    }
}

/// The module of a chain of lumped and rigid links, from [`crate::derive`].
fn lumped(
    model: &Model,
    source: &SourceFile,
    param_names: &[Ident],
) -> Result<Generated, Diagnostics> {
    let d = derive(model).map_err(|e| Diagnostics(vec![e]))?;
    // M(q), h and ∂V_g/∂q once: their functions and the tangent's derivatives both read them.
    let (mass, h, g) = (d.mass_matrix(), d.velocity_terms(), d.gravity_forces());
    let lin = d.linearize();
    let (p, pq, pqqd) = (Args::P, Args::PQ, Args::PQQD);
    let dof = quote!(DOF);
    let (nu, ny, one) = (quote!(NU), quote!(NY), quote!(1));
    let list = [
        Function {
            name: "mass_matrix",
            doc: " M(q): the full nonlinear mass matrix, M_ij = C_ij cos(q_i − q_j) + J_ij.".into(),
            args: pq,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: mass.clone(),
        },
        Function {
            name: "h",
            doc: " h(q, q̇): Coriolis and centrifugal terms, h_i = Σ_j C_ij sin(q_i − q_j) q̇_j²."
                .into(),
            args: pqqd,
            rows: dof.clone(),
            cols: one.clone(),
            entries: column(h.clone()),
        },
        Function {
            name: "gravity",
            doc: " ∂V_g/∂q: the gravity terms of the equations (zero without `gravity`).".into(),
            args: pq,
            rows: dof.clone(),
            cols: one.clone(),
            entries: column(g.clone()),
        },
        Function {
            name: "stiffness_matrix",
            doc: " K: fictitious-joint springs and reducer elasticity.".into(),
            args: p,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: d.stiffness.clone(),
        },
        Function {
            name: "gravity_stiffness_matrix",
            doc: " ∂²V_g/∂q² at rest: what gravity adds to K in the linearisation.".into(),
            args: p,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: sub(&lin.stiffness, &d.stiffness),
        },
        Function {
            name: "damping_matrix",
            doc: " D: rotor viscous friction and joint damping.".into(),
            args: p,
            rows: dof.clone(),
            cols: dof.clone(),
            entries: d.damping.clone(),
        },
        Function {
            name: "input_matrix",
            doc: " B: column j is the generalised force of input j per unit.".into(),
            args: p,
            rows: dof.clone(),
            cols: nu.clone(),
            entries: d.input.clone(),
        },
        Function {
            name: "output_position_matrix",
            doc: " Cq: the linearised outputs' dependence on q (y = Cq q + Cv q̇ about rest)."
                .into(),
            args: p,
            rows: ny.clone(),
            cols: dof.clone(),
            entries: lin.cq.clone(),
        },
        Function {
            name: "output_rate_matrix",
            doc: " Cv: the linearised outputs' dependence on q̇ (`.rate` outputs).".into(),
            args: p,
            rows: ny.clone(),
            cols: dof.clone(),
            entries: lin.cv.clone(),
        },
        Function {
            name: "outputs",
            doc: " y(q, q̇): every output, nonlinear (a tip position is Σ a_i sin q_i).".into(),
            args: pqqd,
            rows: ny.clone(),
            cols: one.clone(),
            entries: column(d.outputs.clone()),
        },
    ];
    let mut code = TokenStream::new();
    let mut stats = Vec::new();
    functions(&list, model, &d.coords, param_names, &mut code, &mut stats)?;
    let (tangent, ops) = nonlinear_tangent(&d, (&mass, &h, &g), model, param_names)
        .map_err(|e| Diagnostics(vec![e]))?;
    code.extend(tangent);
    stats.push(FunctionStats {
        name: "nonlinear_tangent".into(),
        ops,
    });
    let trait_items = quote! {
        fn nonlinear_tangent(
            &self,
            q: &[f64],
            qd: &[f64],
            a: &[f64],
        ) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
            let (kq, kv) = nonlinear_tangent(self, &vector(q), &vector(qd), &vector(a));
            Some((dynamic(&kq), dynamic(&kv)))
        }
    };
    let doc = format!(
        "The equations of motion of `{}` ({}), generated by flexdyn:\n\
         M(q) q̈ + h(q, q̇) + D q̇ + K q + gravity(q) = B u, y = outputs(q, q̇).\n\
         Coordinates: {}.",
        model.name,
        source.name,
        d.coords.join(", ")
    );
    let state_space = state_space_of_functions(
        "Fails when M(0) is not positive definite or gravity holds the rest position\n\
         out of equilibrium.",
        TokenStream::new(),
    );
    let tokens = module(
        model,
        source,
        param_names,
        Parts {
            doc,
            coords: d.coords.clone(),
            inputs: d.inputs.clone(),
            outputs: d.output_names.clone(),
            consts: TokenStream::new(),
            code,
            state_space,
            frozen: Vec::new(),
            trait_items,
        },
    );
    Ok(Generated { tokens, stats })
}

/// Where one derivative of the tangent goes: `kq[(i, k)] += value · a[j]` for a mass-matrix
/// entry M_ij differentiated by q_k, `kq[(i, k)] += value` for h and g, `kv[(i, k)] += value`
/// for h differentiated by q̇_k.
enum Slot {
    Mass(usize, usize, usize),
    Q(usize, usize),
    V(usize, usize),
}

/// `nonlinear_tangent(p, q, qd, a)`: ∂(M(q) a + h + gravity)/∂q and ∂h/∂q̇, every entry
/// differentiated symbolically. Why it is generated rather than differenced: the stiff
/// integrator refreshes its Newton matrix from it, and a difference quotient costs 2n + 1
/// evaluations of M, h and gravity where this is one pass. Only the variables an entry reads
/// are differentiated by (M_ij reads q_i and q_j), so the function is O(n²), like M.
/// The second argument is the derivation's M(q), h and ∂V_g/∂q, as `lumped` built them.
fn nonlinear_tangent(
    d: &crate::derive::Derived,
    (mass, h, g): (&[Vec<Expr>], &[Expr], &[Expr]),
    model: &Model,
    param_names: &[Ident],
) -> Result<(TokenStream, usize), Diagnostic> {
    let mut exprs = Vec::new();
    let mut slots = Vec::new();
    let mut push = |e: Expr, slot: Slot| {
        if !e.is_zero() {
            exprs.push(e);
            slots.push(slot);
        }
    };
    for (i, row) in mass.iter().enumerate() {
        for (j, m_ij) in row.iter().enumerate() {
            for v in m_ij.free_vars() {
                if let Var::Coord(k) = v {
                    push(m_ij.diff(v), Slot::Mass(i, j, k as usize));
                }
            }
        }
    }
    for (i, (h_i, g_i)) in h.iter().zip(g).enumerate() {
        for e in [h_i, g_i] {
            for v in e.free_vars() {
                match v {
                    Var::Coord(k) => push(e.diff(v), Slot::Q(i, k as usize)),
                    Var::Rate(k) => push(e.diff(v), Slot::V(i, k as usize)),
                    _ => {}
                }
            }
        }
    }
    let code = emit_values(
        "nonlinear_tangent",
        &exprs,
        Args::PQQD,
        model,
        &d.coords,
        param_names,
    )?;
    let mut sets = TokenStream::new();
    for (value, slot) in code.values.iter().zip(&slots) {
        sets.extend(match *slot {
            Slot::Mass(i, j, k) => {
                let (i, j, k) = (index(i), index(j), index(k));
                quote!(kq[(#i, #k)] += #value * a[#j];)
            }
            Slot::Q(i, k) => {
                let (i, k) = (index(i), index(k));
                quote!(kq[(#i, #k)] += #value;)
            }
            Slot::V(i, k) => {
                let (i, k) = (index(i), index(k));
                quote!(kv[(#i, #k)] += #value;)
            }
        });
    }
    let body = &code.body;
    let ty = quote!(::flexdyn::nalgebra::SMatrix::<f64, DOF, DOF>);
    let vec = quote!(::flexdyn::nalgebra::SVector<f64, DOF>);
    let tokens = quote! {
        /// The tangents of the nonlinear terms at (q, q̇) with the acceleration a:
        /// (∂(M(q) a + h(q, q̇) + gravity(q))/∂q, ∂h/∂q̇), differentiated symbolically. With
        /// K and D added they are the stiff integrator's Newton matrices
        /// (`MechanicalModel::nonlinear_tangent`).
        #[must_use]
        pub fn nonlinear_tangent(p: &Params, q: &#vec, qd: &#vec, a: &#vec) -> (#ty, #ty) {
            #body
            let mut kq = #ty::zeros();
            let mut kv = #ty::zeros();
            #sets
            (kq, kv)
        }
    };
    Ok((tokens, code.ops))
}

#[cfg(test)]
mod tests;
