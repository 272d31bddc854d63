//! Simulation stage, experiments of generated code: the input laws of an `experiment` block
//! as `flexdyn::model!` compiles them (straight-line Rust), made into the simulator's
//! [`Inputs`] with the same switch times as the laws of a model read at run time.
//!
//! **Switch times.** Generated code knows each law's *switching functions* g (of a
//! comparison `a < b`, `a − b`; of `sign`, `abs`, `min`, `max`, their argument or the
//! difference of their arguments, as the front end's `dsl::eval` defines them), but not an
//! enclosure of them. They are scanned on [`SCAN`] equal steps of the window, and a change of
//! the discrete state sign(g) between two scan points is refined by bisection down to two
//! adjacent floating-point numbers: the switch is the first representable time with the new
//! state, the same rule (and for a simple zero the same float) as the front end's. Two zeros
//! of one g closer than a scan step are not found: laws of a generated experiment should
//! switch no faster than that (for a 2 s run, 0.12 ms).

use super::{Grid, Inputs};

/// Scan steps over a run for sign changes of the switching functions.
pub const SCAN: usize = 1 << 14;

/// An experiment as generated code describes it: what a run needs besides the model.
pub trait Experiment {
    /// The experiment's name in its file.
    fn name(&self) -> &str;
    /// Duration, s.
    fn duration(&self) -> f64;
    /// Sample interval of the record, s.
    fn sample(&self) -> f64;
    /// Number of inputs (the model's).
    fn inputs(&self) -> usize;
    /// Whether a law names an output (a feedback law).
    fn reads_outputs(&self) -> bool;
    /// Whether every law is constant between switch times (a bang-bang): those pieces are
    /// then propagated by the exact zero-order hold.
    fn piecewise_constant(&self) -> bool;
    /// The laws at time `t` and outputs `y` into `u`.
    fn law(&self, t: f64, y: &[f64], u: &mut [f64]);
    /// Number of switching functions of time.
    fn switching_functions(&self) -> usize;
    /// The switching functions at `t` into `g`.
    fn switching(&self, t: f64, g: &mut [f64]);

    /// The sample times, 0 to the duration inclusive (as the front end counts them).
    fn grid(&self) -> Grid {
        Grid {
            dt: self.sample(),
            count: (self.duration() / self.sample() + 1e-9).floor() as usize + 1,
        }
    }
}

/// An [`Experiment`]'s laws as the simulator's [`Inputs`].
#[derive(Debug)]
pub struct Laws<'a, E: ?Sized>(pub &'a E);

fn state(g: f64) -> i8 {
    if g.is_nan() {
        2
    } else if g > 0.0 {
        1
    } else if g < 0.0 {
        -1
    } else {
        0
    }
}

impl<E: Experiment + ?Sized> Laws<'_, E> {
    fn g(&self, k: usize, t: f64, buf: &mut [f64]) -> f64 {
        self.0.switching(t, buf);
        buf[k]
    }

    /// The first float after `a` whose state differs from that at `a`, within (a, b].
    fn bisect(&self, k: usize, mut a: f64, mut b: f64, buf: &mut [f64]) -> f64 {
        let sa = state(self.g(k, a, buf));
        loop {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                return b;
            }
            if state(self.g(k, m, buf)) == sa {
                a = m;
            } else {
                b = m;
            }
        }
    }
}

impl<E: Experiment + ?Sized> Inputs for Laws<'_, E> {
    fn count(&self) -> usize {
        self.0.inputs()
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        self.0.law(t, &[], out);
    }
    fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        let ng = self.0.switching_functions();
        let mut out = Vec::new();
        if ng == 0 || t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
            return out;
        }
        let mut buf = vec![0.0; ng];
        let at = |i: usize| t0 + (t1 - t0) * (i as f64 / SCAN as f64);
        let mut prev = vec![0i8; ng];
        self.0.switching(t0, &mut buf);
        for (p, g) in prev.iter_mut().zip(&buf) {
            *p = state(*g);
        }
        for i in 1..=SCAN {
            let (a, b) = (at(i - 1), at(i));
            self.0.switching(b, &mut buf);
            let now: Vec<i8> = buf.iter().map(|g| state(*g)).collect();
            for k in 0..ng {
                if now[k] != prev[k] {
                    out.push(self.bisect(k, a, b, &mut buf));
                }
            }
            prev = now;
        }
        out.sort_by(f64::total_cmp);
        // As the front end: one switch for a zero on a scan point, none at the window's ends.
        let close = |a: f64, b: f64| (b - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs());
        let span = t0.abs().max(t1.abs());
        let mut merged: Vec<f64> = Vec::with_capacity(out.len());
        for t in out {
            let at_end = (t - t0).abs() <= 4.0 * f64::EPSILON * span
                || (t1 - t).abs() <= 4.0 * f64::EPSILON * span;
            if at_end || !(t > t0 && t < t1) {
                continue;
            }
            match merged.last() {
                Some(&p) if close(p, t) => {}
                _ => merged.push(t),
            }
        }
        merged
    }
    fn constant_near(&self, _t: f64) -> bool {
        self.0.piecewise_constant()
    }
    fn reads_outputs(&self) -> bool {
        self.0.reads_outputs()
    }
    fn eval_closed(&self, t: f64, y: &[f64], out: &mut [f64]) {
        self.0.law(t, y, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `if t < 0.2 then 8 else if t < 0.4 then -8 else 0`, written as generated code would.
    struct BangBang;

    impl Experiment for BangBang {
        fn name(&self) -> &str {
            "bang_bang"
        }
        fn duration(&self) -> f64 {
            2.0
        }
        fn sample(&self) -> f64 {
            0.001
        }
        fn inputs(&self) -> usize {
            1
        }
        fn reads_outputs(&self) -> bool {
            false
        }
        fn piecewise_constant(&self) -> bool {
            true
        }
        fn law(&self, t: f64, _y: &[f64], u: &mut [f64]) {
            u[0] = if t < 0.2 {
                8.0
            } else if t < 0.4 {
                -8.0
            } else {
                0.0
            };
        }
        fn switching_functions(&self) -> usize {
            2
        }
        fn switching(&self, t: f64, g: &mut [f64]) {
            g[0] = t - 0.2;
            g[1] = t - 0.4;
        }
    }

    #[test]
    fn switch_times_are_the_first_floats_of_the_new_branch() {
        let s = Laws(&BangBang).switches(0.0, 2.0);
        assert_eq!(s.len(), 2);
        // At the switch the law has its new value, one float before it the old one.
        let mut u = [0.0];
        for (t, before, after) in [(s[0], 8.0, -8.0), (s[1], -8.0, 0.0)] {
            BangBang.law(t, &[], &mut u);
            assert_eq!(u[0], after);
            BangBang.law(t.next_down(), &[], &mut u);
            assert_eq!(u[0], before);
        }
        assert_eq!(BangBang.grid().count, 2001);
        assert!(Laws(&BangBang).switches(0.5, 2.0).is_empty());
    }
}
