//! Numeric evaluation stage for simulation: a [`Tape`] bound to the model's parameter values,
//! so that the integrator's thousands of evaluations of M(q) and h(q, q̇) do only the work that
//! depends on the state.
//!
//! Three rewrites happen when a tape is bound, each exact up to rounding:
//! * **parameters are folded**: every operation whose operands are all constants or
//!   parameters is evaluated once (with the tape's own operation semantics), so coefficient
//!   products such as `0.0083·l1²·l2·ρ` cost nothing per evaluation;
//! * **angle differences are expanded**: `cos(q_i ± q_j)` and `sin(q_i ± q_j)` become products
//!   of the coordinates' own sines and cosines, computed once per evaluation (`sin_cos`), which
//!   turns the chain's O(n²) libm calls into O(n) (the same rewrite as the code generator's,
//!   [`crate::codegen`]);
//! * **dead code is dropped**: what only fed folded or expanded operations.
//!
//! What remains is a flat instruction list over one slot array (constants, coordinates, rates,
//! time, the sines and cosines, then one slot per instruction).

use std::sync::Mutex;

use super::eval::Env;
use super::expr::{Func, Var};
use super::tape::{Op, Tape};

/// One instruction; its result goes to the slot after the previous instruction's. Operands
/// are slot indices.
#[derive(Clone, Copy, Debug)]
enum Instr {
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Neg(u32),
    Powi(u32, i32),
    Powf(u32, f64),
    Pow(u32, u32),
    Sqrt(u32),
    Func(Func, u32),
    /// `a·b + c`, a product read only by this sum (half the dispatches of a sum of products).
    MulAdd(u32, u32, u32),
    /// `c − a·b`.
    MulSub(u32, u32, u32),
    /// `cos(q_i ± q_j)` from the sine slots of i and j (the cosine is the next slot);
    /// `true` for the sum.
    CosPair(u32, u32, bool),
    /// `sin(q_i ± q_j)`, likewise.
    SinPair(u32, u32, bool),
}

/// A tape bound to parameter values (module docs).
#[derive(Debug)]
pub struct Program {
    code: Vec<Instr>,
    /// The constants, at slots `0..consts.len()`.
    consts: Vec<f64>,
    /// Coordinates and rates read, and whether time is: copied to their slots first.
    nq: usize,
    nqd: usize,
    /// Coordinates whose sine and cosine are needed, each with its sine's slot.
    angles: Vec<(u32, u32)>,
    /// First slot of the instructions' results.
    base: usize,
    outputs: Vec<u32>,
    scratch: Mutex<Vec<f64>>,
}

impl Clone for Program {
    fn clone(&self) -> Self {
        Program {
            code: self.code.clone(),
            consts: self.consts.clone(),
            nq: self.nq,
            nqd: self.nqd,
            angles: self.angles.clone(),
            base: self.base,
            outputs: self.outputs.clone(),
            scratch: Mutex::new(Vec::new()),
        }
    }
}

/// What a tape temporary is once the parameters are known.
#[derive(Clone, Copy)]
enum Value {
    Const(f64),
    Var(Var),
    /// `sin q_i` (false) or `cos q_i` (true).
    Trig(u32, bool),
    /// Computed at run time by the instruction made from tape op `k`.
    Op,
}

fn binary(op: &Op, x: f64, y: f64) -> f64 {
    match *op {
        Op::Add(..) => x + y,
        Op::Sub(..) => x - y,
        Op::Mul(..) => x * y,
        Op::Div(..) => x / y,
        Op::Pow(..) => x.powf(y),
        _ => f64::NAN,
    }
}

impl Program {
    /// Binds `tape` to `params` (SI values indexed like the model's parameters).
    ///
    /// # Panics
    /// If the tape reads a parameter outside `params`.
    pub fn bind(tape: &Tape, params: &[f64]) -> Program {
        let ops = tape.ops();
        let coord = |v: Value| match v {
            Value::Var(Var::Coord(i)) => Some(i),
            _ => None,
        };
        // Pass 1: what each temporary is.
        let mut val: Vec<Value> = Vec::with_capacity(ops.len());
        for op in ops {
            let c = |k: u32| match val[k as usize] {
                Value::Const(x) => Some(x),
                _ => None,
            };
            let v = match *op {
                Op::Const(x) => Value::Const(x),
                Op::Load(Var::Param(i)) => match params.get(i as usize) {
                    Some(&x) => Value::Const(x),
                    None => panic!("Program::bind: parameter {i} out of range"),
                },
                Op::Load(v) => Value::Var(v),
                Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::Pow(a, b) => {
                    match (c(a), c(b)) {
                        (Some(x), Some(y)) => Value::Const(binary(op, x, y)),
                        _ => Value::Op,
                    }
                }
                Op::Neg(a) => c(a).map_or(Value::Op, |x| Value::Const(-x)),
                Op::Powi(a, n) => c(a).map_or(Value::Op, |x| Value::Const(x.powi(n))),
                Op::Powf(a, e) => c(a).map_or(Value::Op, |x| Value::Const(x.powf(e))),
                Op::Sqrt(a) => c(a).map_or(Value::Op, |x| Value::Const(x.sqrt())),
                Op::Func(f, a) => match (c(a), coord(val[a as usize])) {
                    (Some(x), _) => Value::Const(f.apply_f64(x)),
                    (None, Some(i)) if matches!(f, Func::Sin | Func::Cos) => {
                        Value::Trig(i, f == Func::Cos)
                    }
                    _ => Value::Op,
                },
            };
            val.push(v);
        }
        // The angle pair of a trig op on `q_i ± q_j`.
        let pair = |op: &Op| -> Option<(Func, u32, u32, bool)> {
            let Op::Func(f @ (Func::Sin | Func::Cos), a) = *op else {
                return None;
            };
            let (x, y, plus) = match ops[a as usize] {
                Op::Add(x, y) => (x, y, true),
                Op::Sub(x, y) => (x, y, false),
                _ => return None,
            };
            Some((f, coord(val[x as usize])?, coord(val[y as usize])?, plus))
        };
        // Pass 2: liveness from the outputs; an expanded pair reads only sines and cosines.
        let mut live = vec![false; ops.len()];
        for &o in tape.outputs() {
            live[o as usize] = true;
        }
        let mut angle_used = std::collections::BTreeSet::new();
        for k in (0..ops.len()).rev() {
            if !live[k] {
                continue;
            }
            match val[k] {
                Value::Trig(i, _) => {
                    angle_used.insert(i);
                }
                Value::Op => {
                    if let Some((_, i, j, _)) = pair(&ops[k]) {
                        angle_used.insert(i);
                        angle_used.insert(j);
                    } else {
                        for a in ops[k].operands() {
                            live[a as usize] = true;
                        }
                    }
                }
                Value::Const(_) | Value::Var(_) => {}
            }
        }
        // Pass 3: slots. Constants first (only those read), then q, q̇, t, sin/cos, results.
        let mut consts = Vec::new();
        let mut const_slot = vec![u32::MAX; ops.len()];
        let mut nq = 0;
        let mut nqd = 0;
        let reads = |k: usize| -> Vec<u32> {
            match val[k] {
                Value::Op if pair(&ops[k]).is_none() => ops[k].operands().collect(),
                _ => Vec::new(),
            }
        };
        let mut needed = vec![false; ops.len()];
        for &o in tape.outputs() {
            needed[o as usize] = true;
        }
        let mut uses = vec![0u32; ops.len()];
        for &o in tape.outputs() {
            uses[o as usize] += 1;
        }
        for k in 0..ops.len() {
            if live[k] {
                for a in reads(k) {
                    needed[a as usize] = true;
                    uses[a as usize] += 1;
                }
            }
        }
        // A product read once, by a sum or difference, is fused into it: `fuse[k]` is the
        // sum's other operand and the product.
        let runtime_mul = |y: u32| {
            let y = y as usize;
            matches!(val[y], Value::Op) && uses[y] == 1 && matches!(ops[y], Op::Mul(..))
        };
        let mut fuse: Vec<Option<(u32, u32, bool)>> = vec![None; ops.len()];
        let mut fused = vec![false; ops.len()];
        for k in 0..ops.len() {
            if !live[k] || !matches!(val[k], Value::Op) {
                continue;
            }
            let pick = match ops[k] {
                Op::Add(x, y) if runtime_mul(y) => Some((x, y, true)),
                Op::Add(x, y) if runtime_mul(x) => Some((y, x, true)),
                Op::Sub(x, y) if runtime_mul(y) => Some((x, y, false)),
                _ => None,
            };
            if let Some((other, y, plus)) = pick {
                fuse[k] = Some((other, y, plus));
                fused[y as usize] = true;
            }
        }
        for k in 0..ops.len() {
            if !needed[k] {
                continue;
            }
            match val[k] {
                Value::Const(x) => {
                    const_slot[k] = slot(consts.len());
                    consts.push(x);
                }
                Value::Var(Var::Coord(i)) => nq = nq.max(i as usize + 1),
                Value::Var(Var::Rate(i)) => nqd = nqd.max(i as usize + 1),
                _ => {}
            }
        }
        let c0 = consts.len();
        let q0 = c0;
        let qd0 = q0 + nq;
        let t0 = qd0 + nqd;
        let trig0 = t0 + 1;
        let angles: Vec<(u32, u32)> = angle_used
            .iter()
            .enumerate()
            .map(|(k, &i)| (i, slot(trig0 + 2 * k)))
            .collect();
        let sin_slot = |i: u32| -> u32 {
            let k = angles.partition_point(|&(j, _)| j < i);
            angles[k].1
        };
        let base = trig0 + 2 * angles.len();
        let mut code = Vec::new();
        let mut at = vec![u32::MAX; ops.len()];
        for (k, op) in ops.iter().enumerate() {
            at[k] = match val[k] {
                Value::Const(_) => const_slot[k],
                Value::Var(Var::Coord(i)) => slot(q0 + i as usize),
                Value::Var(Var::Rate(i)) => slot(qd0 + i as usize),
                Value::Var(Var::Time) => slot(t0),
                Value::Var(Var::Param(_)) => u32::MAX,
                Value::Trig(i, cos) => sin_slot(i) + u32::from(cos),
                Value::Op if !live[k] || fused[k] => u32::MAX,
                Value::Op => {
                    let s = |a: u32| at[a as usize];
                    let ins = match (pair(op), fuse[k]) {
                        (_, Some((other, y, plus))) => {
                            let Op::Mul(a, b) = ops[y as usize] else {
                                unreachable!("only products are fused")
                            };
                            if plus {
                                Instr::MulAdd(s(a), s(b), s(other))
                            } else {
                                Instr::MulSub(s(a), s(b), s(other))
                            }
                        }
                        (p, None) => match p {
                            Some((Func::Cos, i, j, plus)) => {
                                Instr::CosPair(sin_slot(i), sin_slot(j), plus)
                            }
                            Some((_, i, j, plus)) => Instr::SinPair(sin_slot(i), sin_slot(j), plus),
                            None => match *op {
                                Op::Add(a, b) => Instr::Add(s(a), s(b)),
                                Op::Sub(a, b) => Instr::Sub(s(a), s(b)),
                                Op::Mul(a, b) => Instr::Mul(s(a), s(b)),
                                Op::Div(a, b) => Instr::Div(s(a), s(b)),
                                Op::Pow(a, b) => Instr::Pow(s(a), s(b)),
                                Op::Neg(a) => Instr::Neg(s(a)),
                                Op::Powi(a, n) => Instr::Powi(s(a), n),
                                Op::Powf(a, e) => Instr::Powf(s(a), e),
                                Op::Sqrt(a) => Instr::Sqrt(s(a)),
                                Op::Func(f, a) => Instr::Func(f, s(a)),
                                Op::Const(_) | Op::Load(_) => unreachable!("not an operation"),
                            },
                        },
                    };
                    code.push(ins);
                    slot(base + code.len() - 1)
                }
            };
        }
        let outputs = tape.outputs().iter().map(|&o| at[o as usize]).collect();
        Program {
            code,
            consts,
            nq,
            nqd,
            angles,
            base,
            outputs,
            scratch: Mutex::new(Vec::new()),
        }
    }

    /// Number of outputs.
    pub fn len(&self) -> usize {
        self.outputs.len()
    }

    /// Whether the program has no outputs.
    pub fn is_empty(&self) -> bool {
        self.outputs.is_empty()
    }

    /// Instructions left per evaluation (the sines and cosines not counted).
    pub fn op_count(&self) -> usize {
        self.code.len()
    }

    /// Evaluates every output at `(q, q̇, t)` of `env` (its parameters are not read: they
    /// were bound) into `out`.
    ///
    /// # Panics
    /// If `out.len()` differs from the number of outputs, or `env` has fewer coordinates or
    /// rates than the program reads.
    pub fn eval(&self, env: &Env<'_>, out: &mut [f64]) {
        match self.scratch.try_lock() {
            Ok(mut s) => self.eval_with(env, &mut s, out),
            Err(_) => self.eval_with(env, &mut Vec::new(), out),
        }
    }

    /// As [`Program::eval`], with a caller-owned scratch buffer.
    pub fn eval_with(&self, env: &Env<'_>, scratch: &mut Vec<f64>, out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.outputs.len(),
            "Program::eval: output length"
        );
        let c0 = self.consts.len();
        if scratch.len() != self.base + self.code.len() {
            scratch.clear();
            scratch.resize(self.base + self.code.len(), 0.0);
        }
        let s = scratch.as_mut_slice();
        s[..c0].copy_from_slice(&self.consts);
        let q0 = c0;
        let qd0 = q0 + self.nq;
        s[q0..qd0].copy_from_slice(&env.q[..self.nq]);
        s[qd0..qd0 + self.nqd].copy_from_slice(&env.qd[..self.nqd]);
        s[qd0 + self.nqd] = env.t;
        for &(i, k) in &self.angles {
            let (sn, cs) = env.q[i as usize].sin_cos();
            s[k as usize] = sn;
            s[k as usize + 1] = cs;
        }
        let (head, results) = s.split_at_mut(self.base);
        for (k, ins) in self.code.iter().enumerate() {
            let at = |a: u32| {
                let a = a as usize;
                if a < self.base {
                    head[a]
                } else {
                    results[a - self.base]
                }
            };
            let v = match *ins {
                Instr::Add(a, b) => at(a) + at(b),
                Instr::Sub(a, b) => at(a) - at(b),
                Instr::Mul(a, b) => at(a) * at(b),
                Instr::Div(a, b) => at(a) / at(b),
                Instr::Neg(a) => -at(a),
                Instr::Powi(a, n) => at(a).powi(n),
                Instr::Powf(a, e) => at(a).powf(e),
                Instr::Pow(a, b) => at(a).powf(at(b)),
                Instr::Sqrt(a) => at(a).sqrt(),
                Instr::Func(f, a) => f.apply_f64(at(a)),
                Instr::MulAdd(a, b, c) => at(a) * at(b) + at(c),
                Instr::MulSub(a, b, c) => at(c) - at(a) * at(b),
                Instr::CosPair(i, j, plus) => {
                    let (si, ci, sj, cj) = (at(i), at(i + 1), at(j), at(j + 1));
                    if plus {
                        ci * cj - si * sj
                    } else {
                        ci * cj + si * sj
                    }
                }
                Instr::SinPair(i, j, plus) => {
                    let (si, ci, sj, cj) = (at(i), at(i + 1), at(j), at(j + 1));
                    if plus {
                        si * cj + ci * sj
                    } else {
                        si * cj - ci * sj
                    }
                }
            };
            results[k] = v;
        }
        for (o, &k) in out.iter_mut().zip(&self.outputs) {
            let k = k as usize;
            *o = if k < self.base {
                head[k]
            } else {
                results[k - self.base]
            };
        }
    }
}

fn slot(k: usize) -> u32 {
    u32::try_from(k).unwrap_or(u32::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sym::{Expr, compile};

    fn var(v: Var) -> Expr {
        Expr::var(v)
    }

    /// The bound program agrees with the tape (and the tree) on expressions that exercise
    /// folding, the angle expansion, other functions and shared subexpressions.
    #[test]
    fn agrees_with_the_tape() {
        let (p0, p1) = (var(Var::Param(0)), var(Var::Param(1)));
        let (q0, q1, q2) = (var(Var::Coord(0)), var(Var::Coord(1)), var(Var::Coord(2)));
        let qd1 = var(Var::Rate(1));
        let cos = |e: Expr| e.cos();
        let sin = |e: Expr| e.sin();
        let exprs = vec![
            &(&p0 * &p0) * &cos(&q0 - &q1),
            &(&(&p0 * &p1) * &sin(&q1 + &q2)) * &qd1,
            &sin(q0.clone()) + &cos(q2.clone()),
            (&p1 * &q2).exp() + &p0,
            &p0 * &p1,
            &(&qd1 * &qd1) * &sin(&q2 - &q0),
            (&q0 - &q1).tanh() + var(Var::Time),
            &(&q0 * &qd1) + &q2,
            &q2 - &(&q1 * &qd1),
        ];
        let params = [1.7, -0.3];
        let tape = compile(&exprs);
        let prog = Program::bind(&tape, &params);
        assert!(prog.op_count() < tape.op_count(), "{} ops", prog.op_count());
        // Every sine and cosine of a coordinate or of a sum or difference of two is expanded:
        // none is left to libm.
        let trig = |i: &Instr| matches!(i, Instr::Func(Func::Sin | Func::Cos, _));
        assert!(!prog.code.iter().any(trig), "{:?}", prog.code);
        assert_eq!(prog.angles.len(), 3);
        let fused = |i: &Instr| matches!(i, Instr::MulAdd(..) | Instr::MulSub(..));
        assert!(
            prog.code.iter().filter(|i| fused(i)).count() >= 2,
            "{:?}",
            prog.code
        );
        for (q, qd, t) in [
            ([0.3, -1.2, 2.5], [0.0, 4.0, 0.0], 0.0),
            ([10.0, 9.99, -3.0], [0.0, -0.5, 0.0], 2.5),
        ] {
            let env = Env {
                params: &params,
                q: &q,
                qd: &qd,
                t,
            };
            let mut a = vec![0.0; exprs.len()];
            let mut b = vec![0.0; exprs.len()];
            tape.eval(&env, &mut a);
            prog.eval(&env, &mut b);
            for (k, e) in exprs.iter().enumerate() {
                let tree = e.eval(&env);
                assert!(
                    (a[k] - b[k]).abs() <= 4.0 * f64::EPSILON * (1.0 + tree.abs()),
                    "output {k}: tape {} program {}",
                    a[k],
                    b[k]
                );
            }
        }
    }
}
