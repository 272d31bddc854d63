//! Experiment stage: an experiment's input laws, compiled together — u = f(t, y), where a
//! law may read the time, the model's outputs (closed loop, a feedback law evaluated
//! continuously) and the other inputs (by their laws' values).
//!
//! `y` is every output of the model in the order of [`Model::outputs`] (with `.rate`
//! outputs as rates); `u` every input in the order of [`Model::inputs`]. No output has
//! direct feedthrough ([`crate::model::Output::feedthrough`]), so `y` is a function of the
//! state alone and a law never needs `u` to compute `y`.
//!
//! **Switches.** [`InputLaws::switches`] locates, as [`TimeFn::switches`] does, the zeros
//! of the switching functions that are functions of `t` alone (an input read by another
//! law is substituted by its own law first). A condition, `sign`, `abs`, `min` or `max`
//! whose argument reads an output is *state-dependent*: it is not located in time here —
//! the integrator must handle it (by its error control, or by event location on the
//! state).

use super::{
    Env, EvalError, Node, Signals, TimeFn, contains, lower, substitute_u, switches, time_switching,
};
use crate::model::{Experiment, Model};

/// The compiled input laws of one experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct InputLaws {
    /// One per input; may contain `Y` and `U` nodes.
    laws: Vec<Node>,
    /// Input indices, each after the inputs its law reads.
    order: Vec<usize>,
    /// Whether input `i`'s law reads an output, directly or through other inputs.
    reads_y: Vec<bool>,
    /// Switching functions of `t` alone, over every law with inputs substituted.
    switching: Vec<Node>,
    /// Length of `y`.
    outputs: usize,
}

/// An affine feedback law u = u0(t) + F·y with constant F: what a linear closed-loop
/// simulation needs (the closed loop is the linear system with A + B·F·C).
#[derive(Clone, Debug, PartialEq)]
pub struct Affine {
    /// The open-loop part of each input, a function of `t` with its switches.
    pub u0: Vec<TimeFn>,
    /// Gains, `inputs × outputs`: `f[i][k]` is ∂u_i/∂y_k. Inputs read by other laws are
    /// substituted, so these are the gains from the outputs alone.
    pub f: Vec<Vec<f64>>,
}

/// A law split into its part without outputs and its constant gains on the outputs.
#[derive(Clone)]
struct Lin {
    c: Node,
    f: Vec<f64>,
    /// Whether an output appears at all (even with a gain that cancels).
    has_y: bool,
}

fn each_leaf(n: &Node, f: &mut dyn FnMut(&Node)) {
    match n {
        Node::Const(_) | Node::T | Node::Y(_) | Node::U(_) => f(n),
        Node::Neg(a) | Node::Not(a) | Node::F(_, a) => each_leaf(a, f),
        Node::Add(a, b)
        | Node::Sub(a, b)
        | Node::Mul(a, b)
        | Node::Div(a, b)
        | Node::Pow(a, b)
        | Node::Cmp(_, a, b)
        | Node::And(a, b)
        | Node::Or(a, b)
        | Node::Min(a, b)
        | Node::Max(a, b) => {
            each_leaf(a, f);
            each_leaf(b, f);
        }
        Node::If(c, a, b) => {
            each_leaf(c, f);
            each_leaf(a, f);
            each_leaf(b, f);
        }
    }
}

impl InputLaws {
    /// Compile the input laws of `exp` at the model's parameter values (SI). Errors: an
    /// unknown name, a name that is both a parameter and a signal, an algebraic loop (all
    /// refused by the check stage already), or a count of laws other than the inputs'.
    pub fn compile(model: &Model, exp: &Experiment) -> Result<InputLaws, EvalError> {
        let nu = model.inputs.len();
        if exp.inputs.len() != nu {
            return Err(EvalError::InputCount {
                expected: nu,
                found: exp.inputs.len(),
            });
        }
        let mut signals = Signals::new();
        for (k, o) in model.outputs.iter().enumerate() {
            signals.insert(o.name.clone(), Node::Y(k));
        }
        for (j, i) in model.inputs.iter().enumerate() {
            signals.entry(i.name.clone()).or_insert(Node::U(j));
        }
        let laws = exp
            .inputs
            .iter()
            .map(|e| lower(model, e, Some(&signals)))
            .collect::<Result<Vec<_>, _>>()?;
        let mut deps = vec![Vec::new(); nu];
        for (i, law) in laws.iter().enumerate() {
            each_leaf(law, &mut |n| {
                let reads: Vec<usize> = match n {
                    Node::U(j) => vec![*j],
                    Node::Y(k) if model.outputs.get(*k).is_some_and(|o| o.feedthrough()) => {
                        (0..nu).collect()
                    }
                    _ => Vec::new(),
                };
                for j in reads {
                    if j < nu && !deps[i].contains(&j) {
                        deps[i].push(j);
                    }
                }
            });
        }
        if let Some(cyc) = crate::graph::cycles(&deps).first() {
            let path: Vec<&str> = cyc
                .iter()
                .chain(cyc.first())
                .map(|&k| model.inputs[k].name.as_str())
                .collect();
            return Err(EvalError::AlgebraicLoop {
                path: path.join(" → "),
                span: exp.inputs[cyc[0]].span,
            });
        }
        let order = crate::graph::order(&deps);
        let mut reads_y = vec![false; nu];
        let mut inlined: Vec<Node> = vec![Node::Const(f64::NAN); nu];
        for &i in &order {
            let law = &laws[i];
            let r = contains(law, &|n| match n {
                Node::Y(_) => true,
                Node::U(j) => reads_y.get(*j).copied().unwrap_or(false),
                _ => false,
            });
            reads_y[i] = r;
            let whole = substitute_u(law, &|j| {
                inlined.get(j).cloned().unwrap_or(Node::Const(f64::NAN))
            });
            inlined[i] = whole;
        }
        let mut all = Vec::new();
        for root in &inlined {
            root.collect_switching(&mut all);
        }
        Ok(InputLaws {
            laws,
            order,
            reads_y,
            switching: time_switching(all),
            outputs: model.outputs.len(),
        })
    }

    /// Whether every law is finite wherever time and the outputs are: no division, no
    /// logarithm, no `tan`, … (`TimeFn::pole_free` lists what is allowed), so a scan for
    /// input poles would find none.
    pub fn pole_free(&self) -> bool {
        self.laws.iter().all(Node::pole_free)
    }

    /// Number of inputs (the length of `u`).
    pub fn count(&self) -> usize {
        self.laws.len()
    }

    /// Number of outputs a law may read (the length of `y`).
    pub fn output_count(&self) -> usize {
        self.outputs
    }

    /// Whether some law reads an output (the experiment is a closed loop).
    pub fn reads_outputs(&self) -> bool {
        self.reads_y.iter().any(|&r| r)
    }

    /// Every input at time `t` with outputs `y` into `u` (conditions are 1 or 0). Laws that
    /// read other inputs are evaluated after them. A missing `y` entry reads as NaN.
    pub fn eval(&self, t: f64, y: &[f64], u: &mut [f64]) {
        for &i in &self.order {
            let v = self.laws[i].eval(&Env { t, y, u: &*u });
            if let Some(slot) = u.get_mut(i) {
                *slot = v;
            }
        }
    }

    /// Every time in the open interval (t0, t1) where a law may switch as a function of
    /// time, ascending, without duplicates. Switches that depend on the outputs are not
    /// among them (module docs).
    pub fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        switches(&self.switching, t0, t1)
    }

    /// Whether every input is constant on the open interval around `t` bounded by the
    /// nearest time switches. A law that reads an output is never constant (the state
    /// moves), so this is false for every closed loop.
    pub fn constant_near(&self, t: f64) -> bool {
        if self.reads_outputs() {
            return false;
        }
        let n = self.laws.len();
        let mut u = vec![0.0; n];
        self.eval(t, &[], &mut u);
        let mut varies = vec![false; n];
        let env = Env { t, y: &[], u: &u };
        for &i in &self.order {
            let v = self.laws[i].varies_near(&env, &varies);
            varies[i] = v;
        }
        !varies.iter().any(|&v| v)
    }

    /// The laws as u = u0(t) + F·y, when every law is affine in the outputs with constant
    /// gains: outputs appear only in sums, differences, negations and products or quotients
    /// by constants (not inside conditions or functions, nor multiplied by `t`, by another
    /// output or by a time-varying factor). `None` otherwise (a saturation, a gain
    /// scheduled in time...). Open-loop laws are affine with F = 0.
    pub fn affine(&self) -> Option<Affine> {
        let n = self.laws.len();
        let mut lins: Vec<Option<Lin>> = vec![None; n];
        for &i in &self.order {
            lins[i] = Some(self.split(&self.laws[i], &lins)?);
        }
        let lins: Vec<Lin> = lins.into_iter().collect::<Option<_>>()?;
        Some(Affine {
            f: lins.iter().map(|l| l.f.clone()).collect(),
            u0: lins.into_iter().map(|l| TimeFn::from_root(l.c)).collect(),
        })
    }

    fn split(&self, n: &Node, lins: &[Option<Lin>]) -> Option<Lin> {
        let ny = self.outputs;
        let reads_y = |n: &Node| {
            contains(n, &|m| match m {
                Node::Y(_) => true,
                Node::U(j) => self.reads_y.get(*j).copied().unwrap_or(true),
                _ => false,
            })
        };
        let free = |c: Node| Lin {
            c,
            f: vec![0.0; ny],
            has_y: false,
        };
        let rec = |a: &Node| self.split(a, lins);
        let combine = |a: Lin, b: Lin, c: Node, s: f64| Lin {
            c,
            f: a.f.iter().zip(&b.f).map(|(x, y)| x + s * y).collect(),
            has_y: a.has_y || b.has_y,
        };
        // A factor without outputs and without t: its value is the gain's multiplier.
        let constant =
            |l: &Lin| (!l.has_y && !contains(&l.c, &|m| matches!(m, Node::T))).then(|| l.c.at(0.0));
        Some(match n {
            Node::Y(k) => {
                let mut f = vec![0.0; ny];
                *f.get_mut(*k)? = 1.0;
                Lin {
                    c: Node::Const(0.0),
                    f,
                    has_y: true,
                }
            }
            Node::U(j) => lins.get(*j)?.clone()?,
            Node::Neg(a) => {
                let a = rec(a)?;
                Lin {
                    c: Node::Neg(Box::new(a.c)),
                    f: a.f.iter().map(|x| -x).collect(),
                    has_y: a.has_y,
                }
            }
            Node::Add(a, b) | Node::Sub(a, b) => {
                let (a, b) = (rec(a)?, rec(b)?);
                let (ca, cb) = (Box::new(a.c.clone()), Box::new(b.c.clone()));
                if matches!(n, Node::Add(..)) {
                    combine(a, b, Node::Add(ca, cb), 1.0)
                } else {
                    combine(a, b, Node::Sub(ca, cb), -1.0)
                }
            }
            Node::Mul(a, b) => {
                let (a, b) = (rec(a)?, rec(b)?);
                let c = Node::Mul(Box::new(a.c.clone()), Box::new(b.c.clone()));
                match (a.has_y, b.has_y) {
                    (false, false) => free(c),
                    (true, true) => return None,
                    (true, false) => {
                        let k = constant(&b)?;
                        Lin {
                            c,
                            f: a.f.iter().map(|x| x * k).collect(),
                            has_y: true,
                        }
                    }
                    (false, true) => {
                        let k = constant(&a)?;
                        Lin {
                            c,
                            f: b.f.iter().map(|x| k * x).collect(),
                            has_y: true,
                        }
                    }
                }
            }
            Node::Div(a, b) => {
                let (a, b) = (rec(a)?, rec(b)?);
                let c = Node::Div(Box::new(a.c.clone()), Box::new(b.c.clone()));
                match (a.has_y, b.has_y) {
                    (false, false) => free(c),
                    (_, true) => return None,
                    (true, false) => {
                        let k = constant(&b)?;
                        Lin {
                            c,
                            f: a.f.iter().map(|x| x / k).collect(),
                            has_y: true,
                        }
                    }
                }
            }
            // Everything else is affine only without outputs (then its gains are 0).
            _ if reads_y(n) => return None,
            _ => free(substitute_u(n, &|j| {
                lins.get(j)
                    .and_then(|l| l.as_ref())
                    .map_or(Node::Const(f64::NAN), |l| l.c.clone())
            })),
        })
    }
}
