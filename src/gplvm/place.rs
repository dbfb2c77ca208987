//! Placement of new rows: q(x*) = N(μ*, diag S*) of each new observation y*, fitted with the
//! model held fixed (GPy's `infer_newX`), one row at a time from the q(x) of its nearest
//! training row.
//!
//! With the model fixed, a row's per-point bound ([`Posterior`]'s module docs) is
//!
//! L(μ, S) = c + bᵀψ1(μ, S) + ⟨A, ψ2(μ, S)⟩ − KL(N(μ, S) ‖ N(0, I)),
//!
//! b = βαy*, A = ½β(Σ_d W_d − ααᵀ) (plus ½β(α_dα_dᵀ − W_d) for each missing column d of the row),
//! c = −½D* log(2π/β) − ½β‖y*‖² − ½βD*σ_f² over the row's D* observed columns. Of ψ2's entries
//! ψ2[m,m'] = σ_f⁴ Π_q (1 + 2S_q/ℓ_q²)^-½ exp(−(z_mq − z_m'q)²/(4ℓ_q²) − (μ_q − z̄_q)²/(2S_q + ℓ_q²))
//! only the last exponent depends on q(x*), so A∘σ_f⁴exp(−Δz²/4ℓ²) is one weight per pair of
//! inducing points, formed once per model ([`RowPlacer`]): a step of a row costs M + M(M+1)/2
//! exponentials and nothing of the training data or of the other rows. Rows are independent
//! given the model and are placed in parallel, each by its own L-BFGS over 2Q numbers, so each
//! row's stopping test is its own (one optimisation over many rows stopped with some of them
//! short of their optimum).

use super::fit::{softplus, softplus_grad, softplus_inv};
use super::params::Params;
use super::posterior::Posterior;
use crate::nearest::NearestRows;
use crate::optim::{LbfgsOptions, minimize};
use faer::{Mat, MatRef};
use rayon::prelude::*;
use std::borrow::Cow;
use std::ops::ControlFlow;

/// Rows to a parallel work item.
const ROWS_PER_TASK: usize = 64;

/// A trained model's per-point bound in the form placement evaluates: the pairs of inducing
/// points with their fixed weights.
pub struct RowPlacer<'a> {
    post: &'a Posterior,
    q: usize,
    /// ℓ_q².
    l2: Vec<f64>,
    /// The pairs (m, m'), m ≤ m'.
    pairs: Vec<(usize, usize)>,
    /// Midpoints z̄ of the pairs (P×Q, row-major).
    centres: Vec<f64>,
    /// σ_f⁴ exp(−Σ_q (z_mq − z_m'q)²/(4ℓ_q²)), twice off the diagonal (ψ2 is symmetric).
    shape: Vec<f64>,
    /// A = ½β(Σ_d W_d − ααᵀ) of a complete row (M×M).
    a: Mat<f64>,
    /// Pair weights of a complete row: `shape` ∘ A.
    complete: Vec<f64>,
}

/// One row's bound as a function of its q(x*).
struct RowBound<'p> {
    placer: &'p RowPlacer<'p>,
    /// b = βαy* (M).
    b: Vec<f64>,
    /// The row's pair weights (the placer's own for a complete row).
    weights: Cow<'p, [f64]>,
    constant: f64,
}

impl<'a> RowPlacer<'a> {
    pub fn new(post: &'a Posterior) -> Self {
        let (m, q) = (post.z.nrows(), post.z.ncols());
        let l2: Vec<f64> = post.lengthscales.iter().map(|l| l * l).collect();
        let s4 = post.kernel_variance * post.kernel_variance;
        let mut pairs = Vec::with_capacity(m * (m + 1) / 2);
        let mut centres = Vec::with_capacity(m * (m + 1) / 2 * q);
        let mut shape = Vec::with_capacity(m * (m + 1) / 2);
        for i in 0..m {
            for j in i..m {
                let mut e = 0.0;
                for (k, l2k) in l2.iter().enumerate() {
                    let (a, c) = (post.z[(i, k)], post.z[(j, k)]);
                    e += (a - c) * (a - c) / (4.0 * l2k);
                    centres.push(0.5 * (a + c));
                }
                pairs.push((i, j));
                shape.push(if i == j { 1.0 } else { 2.0 } * s4 * (-e).exp());
            }
        }
        let a = &post.w_sum * (0.5 * post.beta)
            - post.alpha.as_ref() * post.alpha.transpose() * (0.5 * post.beta);
        let mut placer = Self {
            post,
            q,
            l2,
            pairs,
            centres,
            shape,
            a,
            complete: Vec::new(),
        };
        placer.complete = placer.weighted(placer.a.as_ref());
        placer
    }

    /// `shape` ∘ A over the pairs.
    fn weighted(&self, a: MatRef<'_, f64>) -> Vec<f64> {
        self.pairs
            .iter()
            .zip(&self.shape)
            .map(|(&(i, j), s)| s * a[(i, j)])
            .collect()
    }

    /// The bound of the row `y` (D, NaN where missing).
    fn row(&self, y: &[f64]) -> RowBound<'_> {
        let post = self.post;
        let (m, beta) = (post.z.nrows(), post.beta);
        let missing: Vec<usize> = (0..y.len()).filter(|&j| y[j].is_nan()).collect();
        let cells = (y.len() - missing.len()) as f64;
        let yy: f64 = y.iter().filter(|v| !v.is_nan()).map(|v| v * v).sum();
        let b = (0..m)
            .map(|i| {
                let s: f64 = (0..y.len())
                    .filter(|&j| !y[j].is_nan())
                    .map(|j| post.alpha[(i, j)] * y[j])
                    .sum();
                beta * s
            })
            .collect();
        // A missing column gives back its ααᵀ and W terms: ½β(α_dα_dᵀ − W_d).
        let weights = if missing.is_empty() {
            Cow::Borrowed(&self.complete[..])
        } else {
            let mut a = self.a.clone();
            for &d in &missing {
                let (al, w) = (post.alpha.col(d), &post.w_groups[post.col_group[d]]);
                a += Mat::from_fn(m, m, |i, k| 0.5 * beta * (al[i] * al[k] - w[(i, k)]));
            }
            Cow::Owned(self.weighted(a.as_ref()))
        };
        let constant = -0.5 * cells * (2.0 * std::f64::consts::PI / beta).ln()
            - 0.5 * beta * yy
            - 0.5 * beta * cells * post.kernel_variance;
        RowBound {
            placer: self,
            b,
            weights,
            constant,
        }
    }

    /// The per-point bound of the row `y` (D, NaN where missing) at q(x*) = N(mean, diag var),
    /// and its gradient with respect to `mean` and `var` (Q each).
    pub fn bound(&self, y: &[f64], mean: &[f64], var: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
        self.row(y).eval(mean, var)
    }

    /// q(x*) of the row `y` from q(x) = N(mean, diag var), improved by L-BFGS with `opts`
    /// (the start itself where the optimiser fails).
    fn place(
        &self,
        y: &[f64],
        mean: &[f64],
        var: &[f64],
        opts: &LbfgsOptions,
    ) -> (Vec<f64>, Vec<f64>) {
        let q = self.q;
        let row = self.row(y);
        let mut x0 = mean.to_vec();
        x0.extend(var.iter().map(|&s| softplus_inv(s)));
        let objective = |x: &[f64]| {
            let s: Vec<f64> = x[q..].iter().map(|&t| softplus(t)).collect();
            let (v, dm, ds) = row.eval(&x[..q], &s);
            let mut g: Vec<f64> = dm.iter().map(|d| -d).collect();
            g.extend((0..q).map(|k| -ds[k] * softplus_grad(x[q + k])));
            Some((-v, g))
        };
        let x = minimize(x0.clone(), objective, opts, |_| ControlFlow::Continue(()))
            .map_or(x0, |m| m.x);
        (
            x[..q].to_vec(),
            x[q..].iter().map(|&t| softplus(t)).collect(),
        )
    }
}

impl RowBound<'_> {
    fn eval(&self, mean: &[f64], var: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
        let p = self.placer;
        let (z, q) = (&p.post.z, p.q);
        let (mut dm, mut ds) = (vec![0.0; q], vec![0.0; q]);
        // bᵀψ1: ψ1_m = σ_f² Π_q (1 + S_q/ℓ_q²)^-½ exp(−½ Σ_q (μ_q − z_mq)²/(S_q + ℓ_q²)).
        let w1: Vec<f64> = (0..q).map(|k| 1.0 / (var[k] + p.l2[k])).collect();
        let c1 = p.post.kernel_variance * (0..q).map(|k| (p.l2[k] * w1[k]).sqrt()).product::<f64>();
        let mut term1 = 0.0;
        let (mut g1m, mut g1s) = (vec![0.0; q], vec![0.0; q]);
        for (i, &b) in self.b.iter().enumerate() {
            let e: f64 = (0..q).map(|k| (mean[k] - z[(i, k)]).powi(2) * w1[k]).sum();
            let t = b * c1 * (-0.5 * e).exp();
            term1 += t;
            for k in 0..q {
                let r = mean[k] - z[(i, k)];
                g1m[k] += t * r;
                g1s[k] += t * r * r;
            }
        }
        for k in 0..q {
            dm[k] -= g1m[k] * w1[k];
            ds[k] += -0.5 * w1[k] * term1 + 0.5 * g1s[k] * w1[k] * w1[k];
        }
        // ⟨A, ψ2⟩ = c2 Σ_p weight_p exp(−Σ_q (μ_q − z̄_pq)²/(2S_q + ℓ_q²)).
        let w2: Vec<f64> = (0..q).map(|k| 1.0 / (2.0 * var[k] + p.l2[k])).collect();
        let c2 = (0..q).map(|k| (p.l2[k] * w2[k]).sqrt()).product::<f64>();
        let mut sum2 = 0.0;
        let (mut g2m, mut g2s) = (vec![0.0; q], vec![0.0; q]);
        for (c, &w) in p.centres.chunks_exact(q).zip(self.weights.iter()) {
            let e: f64 = (0..q).map(|k| (mean[k] - c[k]).powi(2) * w2[k]).sum();
            let t = w * (-e).exp();
            sum2 += t;
            for k in 0..q {
                let r = mean[k] - c[k];
                g2m[k] += t * r;
                g2s[k] += t * r * r;
            }
        }
        let term2 = c2 * sum2;
        for k in 0..q {
            dm[k] -= 2.0 * c2 * g2m[k] * w2[k];
            ds[k] += -w2[k] * term2 + 2.0 * c2 * g2s[k] * w2[k] * w2[k];
        }
        // −KL(N(μ, S) ‖ N(0, I)).
        let mut kl = 0.0;
        for k in 0..q {
            kl += 0.5 * (mean[k] * mean[k] + var[k] - var[k].ln() - 1.0);
            dm[k] -= mean[k];
            ds[k] -= 0.5 * (1.0 - 1.0 / var[k]);
        }
        (self.constant + term1 + term2 - kl, dm, ds)
    }
}

impl Posterior {
    /// q(x*) for each row of `y_new`, fitted with the model fixed, from the q(x) of the nearest
    /// row of the training data `y_train` (whose q(x) is `train`; [`NearestRows`], exact). A
    /// start looked up among 4 000 evenly spaced rows only gave 0.3–2.9 % of one world's test
    /// rows a worse basin and another state (BENCHMARKS.md).
    pub fn infer(
        &self,
        y_new: MatRef<'_, f64>,
        y_train: MatRef<'_, f64>,
        train: &Params,
        max_iters: usize,
    ) -> (Mat<f64>, Mat<f64>) {
        let opts = LbfgsOptions {
            max_iters,
            ..LbfgsOptions::default()
        };
        self.infer_with(y_new, y_train, train, &opts)
    }

    /// [`Self::infer`] with each row's optimisation run with `opts`.
    pub fn infer_with(
        &self,
        y_new: MatRef<'_, f64>,
        y_train: MatRef<'_, f64>,
        train: &Params,
        opts: &LbfgsOptions,
    ) -> (Mat<f64>, Mat<f64>) {
        let (n, d, q) = (y_new.nrows(), y_new.ncols(), train.q());
        let index = NearestRows::of_matrix(y_train);
        let queries: Vec<f64> = (0..n)
            .flat_map(|i| (0..d).map(move |j| y_new[(i, j)]))
            .collect();
        let nearest: Vec<usize> = index
            .nearest_all(&queries, 1)
            .into_iter()
            .map(|hits| hits.first().map_or(0, |h| h.1))
            .collect();
        let placer = RowPlacer::new(self);
        let placed: Vec<(Vec<f64>, Vec<f64>)> = queries
            .par_chunks(d.max(1) * ROWS_PER_TASK)
            .zip(nearest.par_chunks(ROWS_PER_TASK))
            .flat_map_iter(|(rows, starts)| {
                let placer = &placer;
                rows.chunks(d.max(1)).zip(starts).map(move |(y, &r)| {
                    let m: Vec<f64> = (0..q).map(|k| train.x_mean[(r, k)]).collect();
                    let v: Vec<f64> = (0..q).map(|k| train.x_var[(r, k)]).collect();
                    placer.place(y, &m, &v, opts)
                })
            })
            .collect();
        let mean = Mat::from_fn(n, q, |i, k| placed[i].0[k]);
        let var = Mat::from_fn(n, q, |i, k| placed[i].1[k]);
        (mean, var)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gplvm::bound::Observations;
    use crate::gplvm::bound::tests::problem;
    use crate::gplvm::posterior::tests::new_point_bound;

    /// The row form of the bound equals the ψ-statistics form ([`new_point_bound`])
    /// row by row, value and gradient, with and without missing cells (in the row and in the
    /// training data).
    #[test]
    fn the_row_bound_is_the_per_point_bound() {
        let (obs, p) = problem(10, 3, 2, 4, 21);
        let mut yt = obs.y().to_owned();
        yt[(2, 0)] = f64::NAN;
        yt[(7, 2)] = f64::NAN;
        for post in [
            Posterior::new(&obs, &p).unwrap(),
            Posterior::new(&Observations::new(yt), &p).unwrap(),
        ] {
            let placer = RowPlacer::new(&post);
            let y = faer::mat![
                [0.3, -1.1, 0.7],
                [0.3, f64::NAN, -0.4],
                [f64::NAN, 0.5, f64::NAN]
            ];
            for i in 0..3 {
                let mean = Mat::from_fn(1, 2, |_, k| 0.2 * i as f64 - 0.3 * k as f64);
                let var = Mat::from_fn(1, 2, |_, k| 0.1 + 0.05 * (i + k) as f64);
                let (v, dm, ds) =
                    new_point_bound(&post, y.subrows(i, 1), mean.as_ref(), var.as_ref());
                let row: Vec<f64> = (0..3).map(|j| y[(i, j)]).collect();
                let (rv, rdm, rds) = placer.bound(
                    &row,
                    &[mean[(0, 0)], mean[(0, 1)]],
                    &[var[(0, 0)], var[(0, 1)]],
                );
                assert!((v - rv).abs() < 1e-10 * v.abs().max(1.0), "{v} vs {rv}");
                for k in 0..2 {
                    assert!((dm[(0, k)] - rdm[k]).abs() < 1e-10 * dm[(0, k)].abs().max(1.0));
                    assert!((ds[(0, k)] - rds[k]).abs() < 1e-10 * ds[(0, k)].abs().max(1.0));
                }
            }
        }
    }

    /// Each placed row is at a stationary point of its own bound, above where it started.
    #[test]
    fn each_placed_row_is_at_its_optimum() {
        let (obs, p) = problem(30, 4, 2, 6, 5);
        let post = Posterior::new(&obs, &p).unwrap();
        let y = Mat::from_fn(7, 4, |i, j| ((3 * i + j) as f64 * 0.7).sin());
        let (mean, var) = post.infer(y.as_ref(), obs.y(), &p, 500);
        let placer = RowPlacer::new(&post);
        for i in 0..7 {
            let row: Vec<f64> = (0..4).map(|j| y[(i, j)]).collect();
            let (m, v) = ([mean[(i, 0)], mean[(i, 1)]], [var[(i, 0)], var[(i, 1)]]);
            let (value, dm, ds) = placer.bound(&row, &m, &v);
            for k in 0..2 {
                assert!(dm[k].abs() < 1e-4, "row {i}: ∂μ {}", dm[k]);
                assert!((ds[k] * v[k]).abs() < 1e-4, "row {i}: ∂S {}", ds[k]);
            }
            let start = placer.bound(&row, &[0.0, 0.0], &[1.0, 1.0]).0;
            assert!(value >= start - 1e-12, "row {i}: {value} < {start}");
        }
    }
}
