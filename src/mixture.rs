//! The latent-space mixture that takes the network's answers back to the continuous domain
//! (paper Section III, eqs. 8–9).
//!
//! One full-covariance Gaussian per inducing point, its mean at the inducing point u_k;
//! weights λ_k and covariances Σ_k are fitted by EM to the latent points of the training rows
//! (eq. 8). With `fit_means` the means start at the inducing points and EM moves them too, so
//! that a cluster of latent points no inducing point sits on still gets a component of its own
//! (the separation prior pushes inducing points apart, sometimes off the clusters). Given a multinomial μ over the stream's states from the junction tree, the
//! conditional mixture is Σ_k μ_k N(x | u_k, Σ_k) (eq. 9; the paper's ∏ is a sum), which is
//! sampled for latent locations and decoded through the GP.
//!
//! EM follows scikit-learn's `GaussianMixture(covariance_type="full")` step for step, with the
//! means held fixed or not: responsibilities initialised from the nearest inducing point,
//! N_k = Σ_n r_nk + 10ε, (with `fit_means`) u_k = Σ_n r_nk x_n / N_k,
//! Σ_k = Σ_n r_nk (x_n − u_k)(x_n − u_k)ᵀ / N_k + reg·I (reg = 1e-6), λ_k = N_k / Σ N_k; stop
//! when the mean log-likelihood changes by less than `tol` (1e-3) between iterations, then a
//! final E-step. `tests/fixtures/mixture` checks it against scikit-learn's own M-step code.

use crate::linalg::{jitchol, lower_inverse};
use faer::{Mat, MatRef};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// EM settings (scikit-learn's defaults; the means fixed, as eq. 8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MixtureOptions {
    pub max_iters: usize,
    pub tol: f64,
    pub reg_covar: f64,
    /// Fit the means too, starting from the given ones.
    pub fit_means: bool,
}

impl Default for MixtureOptions {
    fn default() -> Self {
        MixtureOptions {
            max_iters: 100,
            tol: 1e-3,
            reg_covar: 1e-6,
            fit_means: false,
        }
    }
}

/// A full-covariance Gaussian mixture over a stream's latent space.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Mixture {
    /// Component means (M×Q): the inducing points, or where EM moved them.
    #[serde(with = "crate::serde_mat")]
    pub means: Mat<f64>,
    pub weights: Vec<f64>,
    /// Covariances Σ_k, each Q×Q row-major.
    pub covariances: Vec<Vec<f64>>,
    /// Mean log-likelihood of the training points at the end of EM, and EM iterations run.
    pub lower_bound: f64,
    pub iters: usize,
    pub converged: bool,
    #[serde(skip)]
    factors: Vec<Factor>,
}

/// Cholesky factor of a covariance, its inverse and ½ log det.
#[derive(Clone, Debug, Default)]
struct Factor {
    chol: Vec<f64>,
    inv_chol: Vec<f64>,
    half_log_det: f64,
}

/// Why a mixture cannot be fitted.
#[derive(Debug, thiserror::Error)]
pub enum MixtureError {
    #[error("the mixture needs at least one component and one point")]
    Empty,
    #[error("points have {0} latent dimensions but the means have {1}")]
    Dimension(usize, usize),
    #[error("covariance of component {0} is not positive definite even with jitter")]
    NotPositiveDefinite(usize),
}

impl Mixture {
    /// Fits weights and covariances (and with `fit_means` the means) to the points `x` (N×Q),
    /// the means starting at `means` (M×Q).
    pub fn fit(
        x: MatRef<'_, f64>,
        means: MatRef<'_, f64>,
        opts: &MixtureOptions,
    ) -> Result<Mixture, MixtureError> {
        let (n, q, m) = (x.nrows(), x.ncols(), means.nrows());
        if n == 0 || m == 0 {
            return Err(MixtureError::Empty);
        }
        if means.ncols() != q {
            return Err(MixtureError::Dimension(q, means.ncols()));
        }
        // Responsibilities from the nearest mean.
        let mut resp = Mat::<f64>::zeros(n, m);
        for i in 0..n {
            let nearest = (0..m)
                .min_by(|&a, &b| sq(x, i, means, a).total_cmp(&sq(x, i, means, b)))
                .expect("a component");
            resp[(i, nearest)] = 1.0;
        }
        let mut mix = Mixture {
            means: means.to_owned(),
            weights: vec![0.0; m],
            covariances: vec![vec![0.0; q * q]; m],
            lower_bound: f64::NEG_INFINITY,
            iters: 0,
            converged: false,
            factors: Vec::new(),
        };
        mix.m_step(x, resp.as_ref(), opts)?;
        for iter in 1..=opts.max_iters {
            let previous = mix.lower_bound;
            let (bound, r) = mix.e_step(x);
            resp = r;
            mix.m_step(x, resp.as_ref(), opts)?;
            mix.lower_bound = bound;
            mix.iters = iter;
            if (bound - previous).abs() < opts.tol {
                mix.converged = true;
                break;
            }
        }
        Ok(mix)
    }

    /// One component per group of the points `x` (N×Q; `group[i]` < `k`): weights the
    /// groups' shares, means and covariances their points' moments — one M-step from hard
    /// responsibilities, reg·I added as EM's — the latent mixture of a naive rule's states
    /// (`pipeline::model::NaiveStates`). A group without points takes all points' moments at
    /// a weight of about 10⁻⁹.
    pub fn of_groups(x: MatRef<'_, f64>, group: &[u32], k: usize) -> Result<Mixture, MixtureError> {
        let (n, q) = (x.nrows(), x.ncols());
        if n == 0 || k == 0 {
            return Err(MixtureError::Empty);
        }
        let mut size = vec![0usize; k];
        group.iter().for_each(|&g| size[g as usize] += 1);
        let resp = Mat::from_fn(n, k, |i, s| match (group[i] as usize == s, size[s]) {
            (true, _) => 1.0,
            (false, 0) => 1e-9,
            (false, _) => 0.0,
        });
        let mut mix = Mixture {
            means: Mat::zeros(k, q),
            weights: vec![0.0; k],
            covariances: vec![vec![0.0; q * q]; k],
            lower_bound: f64::NEG_INFINITY,
            iters: 0,
            converged: true,
            factors: Vec::new(),
        };
        let opts = MixtureOptions {
            fit_means: true,
            ..MixtureOptions::default()
        };
        mix.m_step(x, resp.as_ref(), &opts)?;
        mix.lower_bound = mix.e_step(x).0;
        Ok(mix)
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Latent dimension.
    pub fn dim(&self) -> usize {
        self.means.ncols()
    }

    /// Rebuilds the Cholesky factors (after deserialising).
    pub fn prepare(&mut self) -> Result<(), MixtureError> {
        let q = self.dim();
        self.factors = self
            .covariances
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let cov = Mat::from_fn(q, q, |i, j| c[i * q + j]);
                let (l, _) = jitchol(cov.as_ref(), "mixture covariance")
                    .map_err(|_| MixtureError::NotPositiveDefinite(k))?;
                let li = lower_inverse(l.as_ref());
                Ok(Factor {
                    chol: (0..q * q).map(|t| l[(t / q, t % q)]).collect(),
                    inv_chol: (0..q * q).map(|t| li[(t / q, t % q)]).collect(),
                    half_log_det: (0..q).map(|i| l[(i, i)].ln()).sum(),
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    /// log N(x | u_k, Σ_k) for a point `x` (length Q).
    pub fn log_component(&self, k: usize, x: &[f64]) -> f64 {
        let q = self.dim();
        let f = &self.factors[k];
        let mut maha = 0.0;
        for i in 0..q {
            let z: f64 = x[..=i]
                .iter()
                .enumerate()
                .map(|(j, xj)| f.inv_chol[i * q + j] * (xj - self.means[(k, j)]))
                .sum();
            maha += z * z;
        }
        -0.5 * (q as f64 * (2.0 * std::f64::consts::PI).ln() + maha) - f.half_log_det
    }

    /// log Σ_k w_k N(x | u_k, Σ_k) for weights `w` (the fitted λ, or a network's μ).
    pub fn log_density(&self, w: &[f64], x: &[f64]) -> f64 {
        let terms: Vec<f64> = (0..self.len())
            .filter(|&k| w[k] > 0.0)
            .map(|k| w[k].ln() + self.log_component(k, x))
            .collect();
        log_sum_exp(&terms)
    }

    /// `count` latent points drawn from Σ_k w_k N(u_k, Σ_k) (rows of the result).
    pub fn sample<R: Rng>(&self, w: &[f64], count: usize, rng: &mut R) -> Mat<f64> {
        let q = self.dim();
        let total: f64 = w.iter().sum();
        let mut out = Mat::<f64>::zeros(count, q);
        for s in 0..count {
            let mut u = rng.random_range(0.0..total);
            let mut k = self.len() - 1;
            for (j, &wj) in w.iter().enumerate() {
                if u < wj {
                    k = j;
                    break;
                }
                u -= wj;
            }
            let eps: Vec<f64> = (0..q).map(|_| StandardNormal.sample(rng)).collect();
            let f = &self.factors[k];
            for i in 0..q {
                let dx: f64 = (0..=i).map(|j| f.chol[i * q + j] * eps[j]).sum();
                out[(s, i)] = self.means[(k, i)] + dx;
            }
        }
        out
    }

    /// p(component k | q(x_n)) for latent points given as Gaussians q(x_n) = N(μ_n, diag S_n)
    /// (rows of `mean` and `var`, N×Q): r_nk ∝ λ_k ∫ N(x | μ_n, S_n) N(x | u_k, Σ_k) dx
    /// = λ_k N(μ_n | u_k, Σ_k + S_n). With S = 0 this is the mixture's own E-step; the
    /// variance of a point the GP-LVM is unsure of widens every component alike, so its
    /// assignment is as uncertain as its latent position. Rows sum to 1 (log space).
    pub fn responsibilities(&self, mean: MatRef<'_, f64>, var: MatRef<'_, f64>) -> Mat<f64> {
        let (n, q, m) = (mean.nrows(), self.dim(), self.len());
        assert_eq!((mean.ncols(), var.nrows(), var.ncols()), (q, n, q));
        let mut resp = Mat::<f64>::zeros(n, m);
        let mut logs = vec![0.0; m];
        let mut cov = vec![0.0; q * q];
        for i in 0..n {
            for (k, l) in logs.iter_mut().enumerate() {
                cov.copy_from_slice(&self.covariances[k]);
                (0..q).for_each(|a| cov[a * q + a] += var[(i, a)]);
                let d: Vec<f64> = (0..q).map(|a| mean[(i, a)] - self.means[(k, a)]).collect();
                *l = self.weights[k].ln() + log_gauss(&d, &mut cov);
            }
            let norm = log_sum_exp(&logs);
            for k in 0..m {
                resp[(i, k)] = (logs[k] - norm).exp();
            }
        }
        resp
    }

    /// Mean log-likelihood and responsibilities under the current parameters.
    fn e_step(&self, x: MatRef<'_, f64>) -> (f64, Mat<f64>) {
        let (n, m) = (x.nrows(), self.len());
        let mut resp = Mat::<f64>::zeros(n, m);
        let mut total = 0.0;
        let mut row = vec![0.0; x.ncols()];
        let mut logs = vec![0.0; m];
        for i in 0..n {
            row.iter_mut().enumerate().for_each(|(j, v)| *v = x[(i, j)]);
            for (k, l) in logs.iter_mut().enumerate() {
                *l = self.weights[k].ln() + self.log_component(k, &row);
            }
            let norm = log_sum_exp(&logs);
            total += norm;
            for k in 0..m {
                resp[(i, k)] = (logs[k] - norm).exp();
            }
        }
        (total / n as f64, resp)
    }

    /// Weights, covariances and (with `fit_means`) means from responsibilities.
    fn m_step(
        &mut self,
        x: MatRef<'_, f64>,
        resp: MatRef<'_, f64>,
        opts: &MixtureOptions,
    ) -> Result<(), MixtureError> {
        let (n, q, m) = (x.nrows(), x.ncols(), self.len());
        let reg = opts.reg_covar;
        let mut nk = vec![10.0 * f64::EPSILON; m];
        for k in 0..m {
            for i in 0..n {
                nk[k] += resp[(i, k)];
            }
        }
        let sum: f64 = nk.iter().sum();
        for k in 0..m {
            self.weights[k] = nk[k] / sum;
            if opts.fit_means {
                for a in 0..q {
                    self.means[(k, a)] =
                        (0..n).map(|i| resp[(i, k)] * x[(i, a)]).sum::<f64>() / nk[k];
                }
            }
            let cov = &mut self.covariances[k];
            cov.iter_mut().for_each(|c| *c = 0.0);
            for i in 0..n {
                let r = resp[(i, k)];
                if r == 0.0 {
                    continue;
                }
                for a in 0..q {
                    let da = x[(i, a)] - self.means[(k, a)];
                    for b in 0..q {
                        cov[a * q + b] += r * da * (x[(i, b)] - self.means[(k, b)]);
                    }
                }
            }
            for (t, c) in cov.iter_mut().enumerate() {
                *c /= nk[k];
                if t / q == t % q {
                    *c += reg;
                }
            }
        }
        self.prepare()
    }
}

fn sq(a: MatRef<'_, f64>, i: usize, b: MatRef<'_, f64>, j: usize) -> f64 {
    (0..a.ncols())
        .map(|c| (a[(i, c)] - b[(j, c)]).powi(2))
        .sum()
}

/// log N(d | 0, C) for a small dense covariance `cov` (Q×Q row-major, overwritten by its
/// Cholesky factor); a covariance that is not positive definite gives −∞.
fn log_gauss(d: &[f64], cov: &mut [f64]) -> f64 {
    let q = d.len();
    if !crate::linalg::cholesky_small_in_place(cov, q) {
        return f64::NEG_INFINITY;
    }
    let (mut maha, mut half_log_det) = (0.0, 0.0);
    let mut z = vec![0.0; q];
    for i in 0..q {
        let t: f64 = (0..i).map(|k| cov[i * q + k] * z[k]).sum();
        z[i] = (d[i] - t) / cov[i * q + i];
        maha += z[i] * z[i];
        half_log_det += cov[i * q + i].ln();
    }
    -0.5 * (q as f64 * (2.0 * std::f64::consts::PI).ln() + maha) - half_log_det
}

/// log Σ exp(v), stable; −∞ for an empty slice.
pub fn log_sum_exp(v: &[f64]) -> f64 {
    let top = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if top == f64::NEG_INFINITY {
        return top;
    }
    top + v.iter().map(|x| (x - top).exp()).sum::<f64>().ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    /// A group's component is its points' moments, by hand; an empty group takes all the
    /// points' mean at a negligible weight.
    #[test]
    fn groups_give_their_moments() {
        let x = Mat::from_fn(5, 1, |i, _| [0.0, 2.0, 10.0, 12.0, 14.0][i]);
        let mix = Mixture::of_groups(x.as_ref(), &[0, 0, 2, 2, 2], 3).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        assert!(
            close(mix.weights[0], 0.4) && close(mix.weights[2], 0.6),
            "{:?}",
            mix.weights
        );
        assert!(mix.weights[1] < 1e-8);
        assert!(close(mix.means[(0, 0)], 1.0) && close(mix.means[(2, 0)], 12.0));
        // Variances 1 and 8/3, plus reg.
        assert!(close(mix.covariances[0][0], 1.0) && close(mix.covariances[2][0], 8.0 / 3.0));
        // (EM's 10ε in N_k pulls it by a relative 10⁻⁶.)
        assert!(
            (mix.means[(1, 0)] - 7.6).abs() < 1e-4,
            "{}",
            mix.means[(1, 0)]
        );
    }

    #[test]
    fn em_recovers_two_known_components_and_sampling_follows_the_weights() {
        let mut rng = StdRng::seed_from_u64(0);
        let n = 4000;
        // Component 0: N((0,0), diag(1, 0.25)); component 1: N((5,5), [[1, .8],[.8, 1]]), 3:1.
        let x = Mat::from_fn(n, 2, |_, _| 0.0);
        let mut x = x;
        for i in 0..n {
            let (a, b): (f64, f64) = (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            );
            if i % 4 == 3 {
                x[(i, 0)] = 5.0 + a;
                x[(i, 1)] = 5.0 + 0.8 * a + 0.6 * b;
            } else {
                x[(i, 0)] = a;
                x[(i, 1)] = 0.5 * b;
            }
        }
        let means = Mat::from_fn(2, 2, |k, _| 5.0 * k as f64);
        let mix = Mixture::fit(x.as_ref(), means.as_ref(), &MixtureOptions::default()).unwrap();
        assert!(mix.converged);
        assert!((mix.weights[0] - 0.75).abs() < 0.01, "{:?}", mix.weights);
        let c = &mix.covariances;
        assert!(
            (c[0][0] - 1.0).abs() < 0.08 && (c[0][3] - 0.25).abs() < 0.03,
            "{c:?}"
        );
        assert!((c[1][1] - 0.8).abs() < 0.1, "{c:?}");
        // Sampling with μ = (0, 1) draws only from component 1.
        let s = mix.sample(&[0.0, 1.0], 2000, &mut rng);
        let mean_x: f64 = (0..2000).map(|i| s[(i, 0)]).sum::<f64>() / 2000.0;
        assert!((mean_x - 5.0).abs() < 0.1, "{mean_x}");
        // The density integrates to one (grid over the plane).
        let h = 0.05;
        let mut total = 0.0;
        for i in 0..400 {
            for j in 0..400 {
                let p = [-5.0 + h * i as f64, -5.0 + h * j as f64];
                total += mix.log_density(&mix.weights, &p).exp() * h * h;
            }
        }
        assert!((total - 1.0).abs() < 2e-3, "{total}");

        // With no latent variance, the responsibilities are the E-step's; a point's variance
        // blurs them (a point half-way between the two means, unsure along x).
        let (_, resp) = mix.e_step(x.as_ref());
        let zero = Mat::<f64>::zeros(n, 2);
        let r = mix.responsibilities(x.as_ref(), zero.as_ref());
        for i in 0..n {
            for k in 0..2 {
                assert!((r[(i, k)] - resp[(i, k)]).abs() < 1e-12);
            }
        }
        let near = Mat::from_fn(1, 2, |_, j| [1.0, 0.0][j]);
        let sharp = mix.responsibilities(near.as_ref(), Mat::<f64>::zeros(1, 2).as_ref());
        let wide = mix.responsibilities(near.as_ref(), Mat::from_fn(1, 2, |_, _| 25.0).as_ref());
        assert!(
            sharp[(0, 0)] > 0.99 && wide[(0, 0)] < sharp[(0, 0)],
            "{sharp:?} {wide:?}"
        );
        // The closed form: λ_k N(μ | u_k, Σ_k + S), normalised.
        let s2 = 25.0;
        let manual: Vec<f64> = (0..2)
            .map(|k| {
                let c = &mix.covariances[k];
                let (a, b, d) = (c[0] + s2, c[1], c[3] + s2);
                let det = a * d - b * b;
                let (dx, dy) = (1.0 - mix.means[(k, 0)], -mix.means[(k, 1)]);
                let maha = (d * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / det;
                mix.weights[k] * (-0.5 * maha).exp() / (2.0 * std::f64::consts::PI * det.sqrt())
            })
            .collect();
        let p0 = manual[0] / (manual[0] + manual[1]);
        assert!((wide[(0, 0)] - p0).abs() < 1e-12, "{} {p0}", wide[(0, 0)]);
    }
}
