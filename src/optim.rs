//! Limited-memory BFGS with a strong-Wolfe line search (Nocedal & Wright 2006, Alg. 7.4, 3.5–3.6).
//!
//! Written here rather than taken from `argmin` because the GP-LVM needs three things at once:
//! value and gradient from one evaluation (the ψ statistics dominate both, and argmin asks for
//! them through separate calls), a per-iteration callback that sees the iterate and can stop the
//! run (the app cancels training and streams intermediate latent states), and graceful handling of
//! trial points where the objective cannot be evaluated (a Cholesky failure is treated as +∞ and
//! the step shortened). Accepted iterates never increase the objective.

use crate::linalg::dot;
use std::ops::ControlFlow;

/// Stopping rules, with scipy's L-BFGS-B defaults as GPy uses them.
#[derive(Clone, Copy, Debug)]
pub struct LbfgsOptions {
    /// Maximum number of iterations (accepted steps).
    pub max_iters: usize,
    /// Number of correction pairs kept (scipy's `m`).
    pub memory: usize,
    /// Stop when the largest gradient entry is below this (scipy's `pgtol`).
    pub grad_tol: f64,
    /// Stop when the relative decrease (f_k − f_{k+1}) / max(|f_k|, |f_{k+1}|, 1) is below this
    /// (scipy's `factr · eps` with `factr = 1e7`).
    pub rel_tol: f64,
    /// Stop when the objective fell by no more than `tol` over the last `window` accepted
    /// steps (a warm-started fit that has stopped moving; `None`: never).
    pub plateau: Option<Plateau>,
}

/// The plateau rule of [`LbfgsOptions::plateau`]: over `window` steps, a decrease of at most
/// `tol` (in the objective's units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plateau {
    pub window: usize,
    pub tol: f64,
}

impl Default for LbfgsOptions {
    fn default() -> Self {
        Self {
            max_iters: 1000,
            memory: 10,
            grad_tol: 1e-5,
            rel_tol: 1e7 * f64::EPSILON,
            plateau: None,
        }
    }
}

/// Why the optimiser stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The gradient is below `grad_tol`.
    GradientTolerance,
    /// The relative decrease fell below `rel_tol`.
    CostTolerance,
    /// `max_iters` iterations were taken.
    MaxIterations,
    /// No step along the search direction (nor along steepest descent) lowered the objective.
    LineSearchFailed,
    /// The callback asked to stop.
    Cancelled,
    /// The objective moved by less than the plateau rule's tolerance over its window.
    Plateau,
}

/// What the callback sees after each accepted step.
pub struct Iterate<'a> {
    pub iter: usize,
    pub x: &'a [f64],
    pub value: f64,
    pub grad_max: f64,
    pub evaluations: usize,
}

/// The result of a run: the best point found.
#[derive(Clone, Debug)]
pub struct Minimum {
    pub x: Vec<f64>,
    pub value: f64,
    pub grad: Vec<f64>,
    pub iters: usize,
    pub evaluations: usize,
    pub stop: Stop,
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// One evaluated point on the line x + α d.
struct Trial {
    alpha: f64,
    value: f64,
    slope: f64,
    x: Vec<f64>,
    grad: Vec<f64>,
}

struct Line<'a, F> {
    f: &'a mut F,
    x: &'a [f64],
    d: &'a [f64],
    evaluations: usize,
}

impl<F: FnMut(&[f64]) -> Option<(f64, Vec<f64>)>> Line<'_, F> {
    /// Evaluates at step α; `None` when the objective is undefined or not finite there.
    fn at(&mut self, alpha: f64) -> Option<Trial> {
        let x: Vec<f64> = self
            .x
            .iter()
            .zip(self.d)
            .map(|(a, b)| a + alpha * b)
            .collect();
        self.evaluations += 1;
        let (value, grad) = (self.f)(&x)?;
        if !value.is_finite() || grad.iter().any(|g| !g.is_finite()) {
            return None;
        }
        Some(Trial {
            alpha,
            value,
            slope: dot(&grad, self.d),
            x,
            grad,
        })
    }
}

const C1: f64 = 1e-4;
const C2: f64 = 0.9;
const MAX_TRIALS: usize = 30;

/// Strong-Wolfe line search from f0 with slope s0 < 0. Returns the accepted trial, or the best
/// trial with sufficient decrease when the Wolfe conditions could not be met in budget.
fn line_search<F: FnMut(&[f64]) -> Option<(f64, Vec<f64>)>>(
    line: &mut Line<'_, F>,
    f0: f64,
    s0: f64,
    alpha0: f64,
) -> Option<Trial> {
    let armijo = |t: &Trial| t.value <= f0 + C1 * t.alpha * s0;
    let mut best: Option<Trial> = None;
    let keep = |best: &mut Option<Trial>, t: &Trial| {
        if armijo(t) && best.as_ref().is_none_or(|b| t.value < b.value) {
            *best = Some(Trial {
                alpha: t.alpha,
                value: t.value,
                slope: t.slope,
                x: t.x.clone(),
                grad: t.grad.clone(),
            });
        }
    };
    // Bracketing phase: (lo value, lo slope, lo alpha) is the last good point.
    let (mut lo_a, mut lo_f, mut lo_s) = (0.0, f0, s0);
    let (mut hi_a, mut hi_f): (f64, Option<f64>);
    let mut alpha = alpha0;
    let mut trials = 0;
    loop {
        trials += 1;
        if trials > MAX_TRIALS {
            return best;
        }
        let Some(t) = line.at(alpha) else {
            // Undefined: too far. Shrink towards the last good point.
            (hi_a, hi_f) = (alpha, None);
            break;
        };
        keep(&mut best, &t);
        if !armijo(&t) || (lo_a > 0.0 && t.value >= lo_f) {
            (hi_a, hi_f) = (alpha, Some(t.value));
            break;
        }
        if t.slope.abs() <= -C2 * s0 {
            return Some(t);
        }
        if t.slope >= 0.0 {
            (hi_a, hi_f) = (lo_a, Some(lo_f));
            (lo_a, lo_f, lo_s) = (t.alpha, t.value, t.slope);
            break;
        }
        (lo_a, lo_f, lo_s) = (t.alpha, t.value, t.slope);
        alpha *= 2.0;
    }
    // Zoom phase between lo and hi: safeguarded quadratic interpolation from lo's value and slope.
    while trials < MAX_TRIALS {
        trials += 1;
        let (a, b) = (lo_a.min(hi_a), lo_a.max(hi_a));
        let width = b - a;
        if width <= 1e-16 * b.max(1.0) {
            break;
        }
        let mut cand = match hi_f {
            Some(hi_f) => {
                let dx = hi_a - lo_a;
                let denom = 2.0 * (hi_f - lo_f - lo_s * dx);
                if denom > 0.0 {
                    lo_a - lo_s * dx * dx / denom
                } else {
                    0.5 * (a + b)
                }
            }
            None => 0.5 * (a + b),
        };
        if !(cand > a + 0.1 * width && cand < b - 0.1 * width) {
            cand = 0.5 * (a + b);
        }
        let Some(t) = line.at(cand) else {
            (hi_a, hi_f) = (cand, None);
            continue;
        };
        keep(&mut best, &t);
        if !armijo(&t) || t.value >= lo_f {
            (hi_a, hi_f) = (cand, Some(t.value));
        } else {
            if t.slope.abs() <= -C2 * s0 {
                return Some(t);
            }
            if t.slope * (hi_a - lo_a) >= 0.0 {
                (hi_a, hi_f) = (lo_a, Some(lo_f));
            }
            (lo_a, lo_f, lo_s) = (t.alpha, t.value, t.slope);
        }
    }
    best
}

/// Minimises `f` from `x0`. `f` returns the value and gradient, or `None` where the objective is
/// undefined (the search then steps back). `x0` itself must evaluate.
///
/// `on_iter` runs after every accepted step and may break to stop the run early.
pub fn minimize<F, C>(
    x0: Vec<f64>,
    mut f: F,
    opts: &LbfgsOptions,
    mut on_iter: C,
) -> Option<Minimum>
where
    F: FnMut(&[f64]) -> Option<(f64, Vec<f64>)>,
    C: FnMut(&Iterate<'_>) -> ControlFlow<()>,
{
    let (mut value, mut grad) = f(&x0)?;
    if !value.is_finite() || grad.iter().any(|g| !g.is_finite()) {
        return None;
    }
    let mut x = x0;
    let mut evaluations = 1;
    let mut s_hist: Vec<Vec<f64>> = Vec::new();
    let mut y_hist: Vec<Vec<f64>> = Vec::new();
    let mut rho: Vec<f64> = Vec::new();
    let mut iters = 0;
    // The objective after each of the last `window` steps (the plateau rule's memory).
    let mut recent = std::collections::VecDeque::new();
    let finish = |x, value, grad, iters, evaluations, stop| Minimum {
        x,
        value,
        grad,
        iters,
        evaluations,
        stop,
    };
    loop {
        if max_abs(&grad) <= opts.grad_tol {
            return Some(finish(
                x,
                value,
                grad,
                iters,
                evaluations,
                Stop::GradientTolerance,
            ));
        }
        if iters >= opts.max_iters {
            return Some(finish(
                x,
                value,
                grad,
                iters,
                evaluations,
                Stop::MaxIterations,
            ));
        }
        // Two-loop recursion: d = −H g.
        let mut d: Vec<f64> = grad.iter().map(|g| -g).collect();
        let k = s_hist.len();
        let mut alphas = vec![0.0; k];
        for i in (0..k).rev() {
            alphas[i] = rho[i] * dot(&s_hist[i], &d);
            d.iter_mut()
                .zip(&y_hist[i])
                .for_each(|(di, yi)| *di -= alphas[i] * yi);
        }
        if k > 0 {
            let gamma = dot(&s_hist[k - 1], &y_hist[k - 1]) / dot(&y_hist[k - 1], &y_hist[k - 1]);
            d.iter_mut().for_each(|di| *di *= gamma);
        }
        for i in 0..k {
            let b = rho[i] * dot(&y_hist[i], &d);
            d.iter_mut()
                .zip(&s_hist[i])
                .for_each(|(di, si)| *di += (alphas[i] - b) * si);
        }
        let mut slope = dot(&grad, &d);
        if slope.is_nan() || slope >= 0.0 {
            // Not a descent direction (round-off): restart from steepest descent.
            s_hist.clear();
            y_hist.clear();
            rho.clear();
            d = grad.iter().map(|g| -g).collect();
            slope = dot(&grad, &d);
        }
        // First step of a fresh memory: a unit-length move, as scipy's first iteration.
        let alpha0 = if s_hist.is_empty() {
            1.0 / d.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300)
        } else {
            1.0
        };
        let mut line = Line {
            f: &mut f,
            x: &x,
            d: &d,
            evaluations: 0,
        };
        let found = line_search(&mut line, value, slope, alpha0.min(1.0));
        evaluations += line.evaluations;
        let Some(t) = found else {
            if s_hist.is_empty() {
                return Some(finish(
                    x,
                    value,
                    grad,
                    iters,
                    evaluations,
                    Stop::LineSearchFailed,
                ));
            }
            s_hist.clear();
            y_hist.clear();
            rho.clear();
            continue;
        };
        let s: Vec<f64> = t.x.iter().zip(&x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = t.grad.iter().zip(&grad).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-10 * dot(&y, &y).sqrt() * dot(&s, &s).sqrt() {
            if s_hist.len() == opts.memory {
                s_hist.remove(0);
                y_hist.remove(0);
                rho.remove(0);
            }
            s_hist.push(s);
            y_hist.push(y);
            rho.push(1.0 / sy);
        }
        let previous = value;
        (x, value, grad) = (t.x, t.value, t.grad);
        iters += 1;
        let info = Iterate {
            iter: iters,
            x: &x,
            value,
            grad_max: max_abs(&grad),
            evaluations,
        };
        if on_iter(&info).is_break() {
            return Some(finish(x, value, grad, iters, evaluations, Stop::Cancelled));
        }
        let scale = previous.abs().max(value.abs()).max(1.0);
        if (previous - value) / scale <= opts.rel_tol {
            return Some(finish(
                x,
                value,
                grad,
                iters,
                evaluations,
                Stop::CostTolerance,
            ));
        }
        if let Some(p) = opts.plateau {
            recent.push_back(previous);
            if recent.len() > p.window {
                recent.pop_front();
            }
            if recent.len() == p.window && recent[0] - value <= p.tol {
                return Some(finish(x, value, grad, iters, evaluations, Stop::Plateau));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rosenbrock(x: &[f64]) -> Option<(f64, Vec<f64>)> {
        let mut f = 0.0;
        let mut g = vec![0.0; x.len()];
        for i in 0..x.len() - 1 {
            let a = x[i + 1] - x[i] * x[i];
            let b = 1.0 - x[i];
            f += 100.0 * a * a + b * b;
            g[i] += -400.0 * a * x[i] - 2.0 * b;
            g[i + 1] += 200.0 * a;
        }
        Some((f, g))
    }

    #[test]
    fn finds_the_rosenbrock_minimum_with_monotone_iterates() {
        let mut last = f64::INFINITY;
        let opts = LbfgsOptions {
            rel_tol: 0.0,
            grad_tol: 1e-8,
            ..Default::default()
        };
        let m = minimize(vec![-1.2, 1.0, -0.5, 0.8], rosenbrock, &opts, |it| {
            assert!(it.value <= last, "objective rose: {} > {last}", it.value);
            last = it.value;
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(m.stop, Stop::GradientTolerance);
        for v in &m.x {
            assert!((v - 1.0).abs() < 1e-6, "{:?}", m.x);
        }
    }

    #[test]
    fn steps_back_from_undefined_regions() {
        // log barrier: undefined for x ≤ 0; the minimum of x − log x is at 1.
        let f = |x: &[f64]| (x[0] > 0.0).then(|| (x[0] - x[0].ln(), vec![1.0 - 1.0 / x[0]]));
        let m = minimize(vec![50.0], f, &LbfgsOptions::default(), |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!((m.x[0] - 1.0).abs() < 1e-4, "{}", m.x[0]);
    }

    /// The plateau rule stops once `window` steps together fall by no more than `tol`, and
    /// never before `window` steps.
    #[test]
    fn the_plateau_rule_stops_a_run_that_has_stopped_moving() {
        let run = |tol: f64| {
            let mut values = vec![rosenbrock(&[-1.2, 1.0, -0.5, 0.8]).unwrap().0];
            let opts = LbfgsOptions {
                rel_tol: 0.0,
                grad_tol: 0.0,
                max_iters: 200,
                plateau: Some(Plateau { window: 5, tol }),
                ..Default::default()
            };
            let m = minimize(vec![-1.2, 1.0, -0.5, 0.8], rosenbrock, &opts, |it| {
                values.push(it.value);
                ControlFlow::Continue(())
            })
            .unwrap();
            (m, values)
        };
        let (m, _) = run(f64::INFINITY);
        assert_eq!((m.stop, m.iters), (Stop::Plateau, 5));
        let (m, values) = run(1e-3);
        assert_eq!(m.stop, Stop::Plateau);
        let k = m.iters;
        assert!(values[k - 5] - values[k] <= 1e-3);
        assert!(
            (5..k).all(|j| values[j - 5] - values[j] > 1e-3),
            "stopped late: {values:?}"
        );
    }

    #[test]
    fn the_callback_can_cancel() {
        let m = minimize(
            vec![-1.2, 1.0],
            rosenbrock,
            &LbfgsOptions::default(),
            |it| {
                if it.iter == 3 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
        )
        .unwrap();
        assert_eq!(m.stop, Stop::Cancelled);
        assert_eq!(m.iters, 3);
    }
}
