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
use crate::linalg::{exp_in_place, sum};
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
    /// Per latent dimension q, the inducing inputs' z_mq (M) and then the pairs' midpoints z̄_pq
    /// (P): the centres of ψ1's and ψ2's exponentials, one dimension contiguous so that the
    /// loops over them vectorise.
    nodes: Vec<Vec<f64>>,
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
        let mut nodes: Vec<Vec<f64>> = (0..q)
            .map(|k| (0..m).map(|i| post.z[(i, k)]).collect())
            .collect();
        let mut shape = Vec::with_capacity(m * (m + 1) / 2);
        for i in 0..m {
            for j in i..m {
                let mut e = 0.0;
                for (k, l2k) in l2.iter().enumerate() {
                    let (a, c) = (post.z[(i, k)], post.z[(j, k)]);
                    e += (a - c) * (a - c) / (4.0 * l2k);
                    nodes[k].push(0.5 * (a + c));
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
            nodes,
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
        self.row(y).eval(mean, var, &mut Vec::new())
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
        let mut exps = Vec::new();
        let objective = |x: &[f64]| {
            let s: Vec<f64> = x[q..].iter().map(|&t| softplus(t)).collect();
            let (v, dm, ds) = row.eval(&x[..q], &s, &mut exps);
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
    /// The bound and its gradient with respect to `mean` and `var`; `exps` is scratch space,
    /// where the M + P exponents of ψ1 and ψ2 are taken together by the vectorised
    /// [`exp_in_place`] (glibc's `exp`, one call per pair, was a third of placement).
    fn eval(&self, mean: &[f64], var: &[f64], exps: &mut Vec<f64>) -> (f64, Vec<f64>, Vec<f64>) {
        let p = self.placer;
        let (q, m) = (p.q, self.b.len());
        let (mut dm, mut ds) = (vec![0.0; q], vec![0.0; q]);
        // ψ1_m = σ_f² Π_q (1 + S_q/ℓ_q²)^-½ exp(−½ Σ_q (μ_q − z_mq)²/(S_q + ℓ_q²)) and
        // ⟨A, ψ2⟩ = c2 Σ_p weight_p exp(−Σ_q (μ_q − z̄_pq)²/(2S_q + ℓ_q²)).
        let w1: Vec<f64> = (0..q).map(|k| 1.0 / (var[k] + p.l2[k])).collect();
        let w2: Vec<f64> = (0..q).map(|k| 1.0 / (2.0 * var[k] + p.l2[k])).collect();
        // The exponents, one latent dimension at a time.
        exps.clear();
        exps.resize(m + p.pairs.len(), 0.0);
        for (k, c) in p.nodes.iter().enumerate() {
            let (x, h1, h2) = (mean[k], 0.5 * w1[k], w2[k]);
            let (e1, e2) = exps.split_at_mut(m);
            e1.iter_mut()
                .zip(&c[..m])
                .for_each(|(e, c)| *e -= h1 * (x - c) * (x - c));
            e2.iter_mut()
                .zip(&c[m..])
                .for_each(|(e, c)| *e -= h2 * (x - c) * (x - c));
        }
        exp_in_place(exps);
        let c1 = p.post.kernel_variance * (0..q).map(|k| (p.l2[k] * w1[k]).sqrt()).product::<f64>();
        let c2 = (0..q).map(|k| (p.l2[k] * w2[k]).sqrt()).product::<f64>();
        // Each node's term: t = b_m c1 exp(·) for ψ1, weight_p exp(·) for ψ2 (c2 outside).
        let (t1, t2) = exps.split_at_mut(m);
        t1.iter_mut().zip(&self.b).for_each(|(e, b)| *e *= b * c1);
        t2.iter_mut()
            .zip(self.weights.iter())
            .for_each(|(e, w)| *e *= w);
        // bᵀψ1 and ⟨A, ψ2⟩ = c2 Σ_p t_p, with their gradients from Σ_j t_j (μ_q − c_jq)^{1,2}.
        let (term1, term2) = (sum(t1), c2 * sum(t2));
        for (k, c) in p.nodes.iter().enumerate() {
            let (f1, s1) = moments(t1, &c[..m], mean[k]);
            let (f2, s2) = moments(t2, &c[m..], mean[k]);
            dm[k] -= f1 * w1[k] + 2.0 * c2 * f2 * w2[k];
            ds[k] += -0.5 * w1[k] * term1 + 0.5 * s1 * w1[k] * w1[k] - w2[k] * term2
                + 2.0 * c2 * s2 * w2[k] * w2[k];
        }
        // −KL(N(μ, S) ‖ N(0, I)).
        let mut kl = 0.0;
        for k in 0..q {
            let (v, gm, gs) = super::bound::kl_entry(mean[k], var[k]);
            kl += v;
            dm[k] += gm;
            ds[k] += gs;
        }
        (self.constant + term1 + term2 - kl, dm, ds)
    }
}

/// (Σ_j t_j (x − c_j), Σ_j t_j (x − c_j)²) with four independent partial sums, so the loop
/// vectorises.
fn moments(t: &[f64], c: &[f64], x: f64) -> (f64, f64) {
    let (mut f, mut s) = ([0.0; 4], [0.0; 4]);
    let (tc, cc) = (t.chunks_exact(4), c.chunks_exact(4));
    let (mut f_rest, mut s_rest) = (0.0, 0.0);
    for (t, c) in tc.remainder().iter().zip(cc.remainder()) {
        let r = x - c;
        f_rest += t * r;
        s_rest += t * r * r;
    }
    for (t, c) in tc.zip(cc) {
        for l in 0..4 {
            let r = x - c[l];
            f[l] += t[l] * r;
            s[l] += t[l] * r * r;
        }
    }
    (
        (f[0] + f[1]) + (f[2] + f[3]) + f_rest,
        (s[0] + s[1]) + (s[2] + s[3]) + s_rest,
    )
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
