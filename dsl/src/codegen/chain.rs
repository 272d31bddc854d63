//! Codegen stage, chains with continuous links: the module of a chain of several links with
//! a continuous one among them (the floating-frame chain of the facade's `chain` module).
//!
//! The module has the items of a lumped chain's, with the same signatures, so that the
//! runtime analyses and simulates it through the same `MechanicalModel` impl. What is fixed
//! at compile time: the file is checked (its errors are compile errors), and the sizes, the
//! coordinate names ([`Model::chain_coordinates`], the rule the command line's chain uses),
//! `Params`, the experiments. The numbers are the command line's own floating-frame assembly
//! at the values of `Params`: every function calls `flexdyn::generated::assembled` on the
//! embedded file (see that module for why there is no straight-line form, and its cache).
//! Extra items:
//! ```text
//!     pub const SOURCE: &str                  // the checked file, embedded
//!     pub fn parameter_values(&Params) -> [f64; PARAMS]   // every parameter, the file's order
//!     pub fn assembled(&Params) -> Result<Rc<flexdyn::generated::Assembled>, ModelError>
//! ```
//! A function that returns a matrix returns NaN in every entry when the chain cannot be
//! assembled at `p` (a field breaking a rule of the language); `assembled` and `state_space`
//! return the error. The nonlinear integrator runs these models with the position error
//! norm, as the command line does (`MechanicalModel::error_norm`).

use proc_macro2::{Ident, TokenStream};
use quote::quote;

use super::emit::index;
use super::{Generated, Parts, module, params, state_space_of_functions};
use crate::diag::{Diagnostics, SourceFile};
use crate::model::Model;

/// The module of a chain with continuous links (module docs).
pub(super) fn chain(
    model: &Model,
    source: &SourceFile,
    param_names: &[Ident],
) -> Result<Generated, Diagnostics> {
    let coords = model.chain_coordinates();
    let values: Vec<TokenStream> = model
        .params
        .iter()
        .zip(param_names)
        .map(|(p, name)| {
            if params::is_independent(p) {
                quote!(p.#name)
            } else {
                quote!(p.#name())
            }
        })
        .collect();
    let count = index(values.len());
    let (text, name) = (&source.text, &source.name);
    let g = quote!(::flexdyn::generated);
    let vector = quote!(::flexdyn::nalgebra::SVector<f64, DOF>);
    let matrix = |r: TokenStream, c: TokenStream| quote!(::flexdyn::nalgebra::SMatrix<f64, #r, #c>);
    let (mdd, mdu, myd) = (
        matrix(quote!(DOF), quote!(DOF)),
        matrix(quote!(DOF), quote!(NU)),
        matrix(quote!(NY), quote!(DOF)),
    );
    let ny_vector = quote!(::flexdyn::nalgebra::SVector<f64, NY>);
    let consts = quote! {
        /// Number of parameters, derived ones included (the length of `parameter_values`).
        pub const PARAMS: usize = #count;
        /// The model file, checked when this module was generated and assembled at run time
        /// by `flexdyn::generated::assembled`.
        pub const SOURCE: &str = #text;
        /// The file's name, as given to the generator.
        pub const SOURCE_NAME: &str = #name;
    };
    let code = quote! {
        /// Every parameter's value at `p`, derived ones included, in the file's order.
        #[must_use]
        pub fn parameter_values(p: &Params) -> [f64; PARAMS] {
            [#(#values),*]
        }

        /// The chain assembled at `p` (once per parameter values and thread): fails when a
        /// field breaks a rule of the language at these values, or the assembly fails.
        pub fn assembled(
            p: &Params,
        ) -> ::core::result::Result<
            ::std::rc::Rc<#g::Assembled>,
            ::flexdyn::runtime::model::ModelError,
        > {
            #g::assembled(SOURCE_NAME, SOURCE, &parameter_values(p))
        }

        /// M(q): the floating-frame chain's mass matrix.
        #[must_use]
        pub fn mass_matrix(p: &Params, q: &#vector) -> #mdd {
            #g::fixed(assembled(p).and_then(|c| c.mass(q.as_slice())))
        }

        /// h(q, q̇): Coriolis and centrifugal terms, the links' own quadratic velocity
        /// terms included.
        #[must_use]
        pub fn h(p: &Params, q: &#vector, qd: &#vector) -> #vector {
            #g::fixed(assembled(p).and_then(|c| c.velocity_terms(q.as_slice(), qd.as_slice())))
        }

        /// ∂V_g/∂q: the gravity terms of the equations (zero without `gravity`).
        #[must_use]
        pub fn gravity(p: &Params, q: &#vector) -> #vector {
            #g::fixed(assembled(p).and_then(|c| c.gravity(q.as_slice())))
        }

        /// K: the links' elastic stiffness, the lumped joints' springs and reducer elasticity.
        #[must_use]
        pub fn stiffness_matrix(p: &Params) -> #mdd {
            #g::fixed(assembled(p).map(|c| c.rest().k.clone()))
        }

        /// ∂²V_g/∂q² at rest: what gravity adds to K in the linearisation.
        #[must_use]
        pub fn gravity_stiffness_matrix(p: &Params) -> #mdd {
            #g::fixed(assembled(p).and_then(|c| c.gravity_stiffness()))
        }

        /// D: modal damping of each continuous link, joint damping, rotor viscous friction.
        #[must_use]
        pub fn damping_matrix(p: &Params) -> #mdd {
            #g::fixed(assembled(p).map(|c| c.rest().d.clone()))
        }

        /// B: column j is the generalised force of input j per unit.
        #[must_use]
        pub fn input_matrix(p: &Params) -> #mdu {
            #g::fixed(assembled(p).map(|c| c.rest().b.clone()))
        }

        /// Cq: the linearised outputs' dependence on q (y = Cq q + Cv q̇ about rest).
        #[must_use]
        pub fn output_position_matrix(p: &Params) -> #myd {
            #g::fixed(assembled(p).map(|c| c.rest().cq.clone()))
        }

        /// Cv: the linearised outputs' dependence on q̇ (`.rate` outputs).
        #[must_use]
        pub fn output_rate_matrix(p: &Params) -> #myd {
            #g::fixed(assembled(p).map(|c| c.rest().cv.clone()))
        }

        /// y(q, q̇): every output, nonlinear.
        #[must_use]
        pub fn outputs(p: &Params, q: &#vector, qd: &#vector) -> #ny_vector {
            #g::fixed(assembled(p).and_then(|c| c.outputs(q.as_slice(), qd.as_slice())))
        }
    };
    let state_space = state_space_of_functions(
        "Fails when the chain cannot be assembled at `p`, or gravity holds the rest\n\
         position out of equilibrium.",
        quote!(assembled(p)?;),
    );
    let doc = format!(
        "The equations of motion of `{}` ({}), generated by flexdyn: a chain with continuous\n\
         links, checked at compile time and assembled at run time by the command line's\n\
         floating-frame chain (`flexdyn::generated`):\n\
         M(q) q̈ + h(q, q̇) + D q̇ + K q + gravity(q) = B u, y = outputs(q, q̇).\n\
         Coordinates: {}.",
        model.name,
        source.name,
        coords.join(", ")
    );
    let tokens = module(
        model,
        source,
        param_names,
        Parts {
            doc,
            coords,
            inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
            outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
            consts,
            code,
            state_space,
            frozen: Vec::new(),
            trait_items: quote! {
                fn error_norm(&self) -> ::flexdyn::runtime::sim::sdirk::ErrorNorm {
                    ::flexdyn::runtime::sim::sdirk::ErrorNorm::Positions
                }
            },
        },
    );
    Ok(Generated {
        tokens,
        stats: Vec::new(),
    })
}
