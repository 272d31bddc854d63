//! Library stage, method override: the typed value of `--method`, parsed in one place and
//! applied to a resolved model with the same bounds and warnings for every verb.

use flexdyn_dsl::check::limits;
use flexdyn_dsl::model::{Discretization, Layout, Model, StiffnessRule};
use std::fmt;
use std::str::FromStr;

use crate::error::Error;

/// A discretisation chosen on the command line (or in Rust) for every flexible link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// `lumped:N`: N fictitious joints per link.
    Lumped(usize),
    /// `modes:N`: N assumed (exact) modes.
    Modes(usize),
    /// `ritz:D`: one polynomial of degree D.
    Ritz(usize),
    /// `elements:N`: N cubic Hermite elements.
    Elements(usize),
    /// `exact`: the transcendental solution (analysis only).
    Exact,
    /// `rigid`: every flexible link made rigid (the hub–payload rigid body), e.g. to see
    /// what the flexibility adds.
    Rigid,
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Method::Lumped(n) => write!(f, "lumped:{n}"),
            Method::Modes(n) => write!(f, "modes:{n}"),
            Method::Ritz(d) => write!(f, "ritz:{d}"),
            Method::Elements(n) => write!(f, "elements:{n}"),
            Method::Exact => f.write_str("exact"),
            Method::Rigid => f.write_str("rigid"),
        }
    }
}

impl FromStr for Method {
    type Err = Error;

    /// `lumped:N`, `modes:N`, `ritz:D`, `elements:N` or `exact`, within the same bounds as
    /// the file's `discretize` (an error says which bound).
    fn from_str(s: &str) -> Result<Self, Error> {
        let usage = |msg: String| Error::Usage(format!("--method `{s}`: {msg}"));
        match s {
            "exact" => return Ok(Method::Exact),
            "rigid" => return Ok(Method::Rigid),
            _ => {}
        }
        let (name, n) = s.split_once(':').ok_or_else(|| {
            usage("expected lumped:N, modes:N, ritz:D, elements:N, rigid or exact".into())
        })?;
        let n: usize = n
            .parse()
            .map_err(|_| usage(format!("`{n}` is not a whole number")))?;
        let bound = |min: usize, max: usize, what: &str| {
            if (min..=max).contains(&n) {
                Ok(n)
            } else {
                Err(usage(format!("{what} must be between {min} and {max}")))
            }
        };
        match name {
            "lumped" => Ok(Method::Lumped(bound(
                1,
                limits::MAX_JOINTS,
                "the number of joints",
            )?)),
            "modes" => Ok(Method::Modes(bound(
                1,
                limits::MAX_MODES,
                "the number of modes",
            )?)),
            "ritz" => Ok(Method::Ritz(bound(
                2,
                limits::MAX_RITZ_DEGREE,
                "the degree",
            )?)),
            "elements" => Ok(Method::Elements(bound(
                1,
                limits::MAX_ELEMENTS,
                "the number of elements",
            )?)),
            "exact" => Err(usage(
                "the exact solution takes no order; write `--method exact --modes K`".into(),
            )),
            _ => Err(usage(format!(
                "unknown method `{name}`; expected lumped, modes, ritz, elements, rigid or exact"
            ))),
        }
    }
}

/// A model with its method replaced, and what the replacement could not carry over.
#[derive(Clone, Debug)]
pub struct Applied {
    /// The model with every flexible link re-discretised.
    pub model: Model,
    /// One line each: options of the file that do not apply to the new method, and
    /// warnings (a degenerate midpoints layout). The command prints them on stderr.
    pub notes: Vec<String>,
}

impl Method {
    /// Whether this is the exact solution (which only `analyze` and `compare` accept).
    pub fn is_exact(self) -> bool {
        self == Method::Exact
    }

    /// The link discretisation for a link that had `old`: a lumped link keeps its layout,
    /// stiffness rule and rotary-inertia option (explicit positions fall back to the seed's
    /// midpoints, since their number changes).
    fn discretization(self, old: &Discretization) -> Option<Discretization> {
        Some(match self {
            Method::Lumped(joints) => {
                let (layout, stiffness, rotary_inertia) = match old {
                    Discretization::Lumped {
                        layout,
                        stiffness,
                        rotary_inertia,
                        ..
                    } => (
                        if *layout == Layout::Explicit {
                            Layout::Midpoints
                        } else {
                            *layout
                        },
                        *stiffness,
                        *rotary_inertia,
                    ),
                    _ => (Layout::Midpoints, StiffnessRule::Seed, false),
                };
                Discretization::Lumped {
                    joints,
                    layout,
                    positions: Vec::new(),
                    stiffness,
                    rotary_inertia,
                }
            }
            Method::Modes(n) => Discretization::Modes(n),
            // The basis on the geometric conditions only, unless the file asked for the
            // seed's moment-free tip (which needs D ≥ 3).
            Method::Ritz(degree) => Discretization::RitzDegree {
                degree,
                moment_free_tip: degree >= 3
                    && matches!(
                        old,
                        Discretization::RitzDegree {
                            moment_free_tip: true,
                            ..
                        }
                    ),
            },
            Method::Elements(n) => Discretization::Elements(n),
            Method::Rigid => Discretization::Rigid,
            Method::Exact => return None,
        })
    }

    /// Replace the discretisation of every flexible (non-rigid) link. The degree-of-freedom
    /// bound of the file applies to the result. `Exact` leaves the model as it is (the
    /// exact solution reads the file's link directly).
    pub fn apply(self, model: &Model) -> Result<Applied, Error> {
        let mut model = model.clone();
        let mut notes = Vec::new();
        for link in &mut model.links {
            if link.method == Discretization::Rigid {
                continue;
            }
            let Some(new) = self.discretization(&link.method) else {
                continue;
            };
            if let Discretization::Lumped {
                layout: Layout::Explicit,
                ..
            } = &link.method
                && matches!(self, Method::Lumped(_))
            {
                notes.push(format!(
                    "--method {self}: link `{}` has explicit joint positions; the new joints use \
                     the midpoints layout",
                    link.name
                ));
            }
            if let Discretization::Lumped {
                joints,
                layout: Layout::Midpoints,
                ..
            } = new
                && joints > limits::MIDPOINTS_WARN
            {
                notes.push(format!(
                    "warning: --method {self}: the midpoints layout with {joints} joints has outer \
                     parts of l/2^{joints}; write `layout = uniform` in link `{}` for many joints",
                    link.name
                ));
            }
            let lumped_new = matches!(new, Discretization::Lumped { .. });
            if !lumped_new && new != Discretization::Rigid && link.joint_damping.is_some() {
                notes.push(format!(
                    "--method {self}: `{}.joint_damping` applies to lumped links only and is left \
                     out (write `modal_damping = [...]` for {self})",
                    link.name
                ));
            }
            if new == Discretization::Rigid
                && (link.joint_damping.is_some() || !link.modal_damping.is_empty())
            {
                notes.push(format!(
                    "--method {self}: `{}` has no elastic coordinates; its joint or modal damping \
                     is left out",
                    link.name
                ));
            } else if lumped_new && !link.modal_damping.is_empty() {
                notes.push(format!(
                    "--method {self}: `{}.modal_damping` applies to modes, ritz and elements and \
                     is left out (write `joint_damping` for lumped links)",
                    link.name
                ));
            }
            link.method = new;
        }
        let dof: usize = model.links.iter().map(|l| l.method.dof()).sum::<usize>()
            + model
                .actuators
                .iter()
                .filter(|a| a.has_rotor_coordinate())
                .count();
        if dof > limits::MAX_DOF {
            return Err(Error::Usage(format!(
                "--method {self}: the model would have {dof} degrees of freedom, more than the \
                 limit of {}",
                limits::MAX_DOF
            )));
        }
        Ok(Applied { model, notes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spelling_parses_and_prints_back() {
        for s in ["lumped:3", "modes:2", "ritz:5", "elements:8", "exact"] {
            let m: Method = s.parse().expect(s);
            assert_eq!(m.to_string(), s);
        }
    }

    #[test]
    fn bounds_and_typos_are_usage_errors() {
        for s in [
            "lumped:0",
            "lumped:101",
            "ritz:1",
            "modes:x",
            "beam:3",
            "exact:3",
            "lumped",
        ] {
            let e = s.parse::<Method>().expect_err(s);
            assert_eq!(e.exit_code(), 2, "{s}");
            assert!(e.to_string().contains(s), "{s}: {e}");
        }
    }
}
