//! Discretisation: each data point's state is an inducing point (paper Section II).
//!
//! The soft assignment of point n is r_nk ∝ `ψ1[n,k]`, the expected kernel similarity between
//! q(x_n) and inducing point k; the hard state is argmax_k r_nk. Alongside come the two numbers a
//! researcher tunes M by: how many inducing points own at least one point, and how far apart the
//! closest two are in lengthscale units.

use super::bound::psi_inputs;
use super::params::Params;
use super::psi::log_psi1;
use faer::{Mat, MatRef};

/// Soft (N×M, rows sum to 1) and hard (N) states.
#[derive(Clone, Debug)]
pub struct Assignment {
    pub soft: Mat<f64>,
    pub hard: Vec<usize>,
}

impl Assignment {
    /// Hard states as each row's heaviest state (ties: the first) of soft weights (N×K, rows
    /// summing to 1).
    pub fn from_weights(soft: Mat<f64>) -> Self {
        let hard = (0..soft.nrows())
            .map(|i| {
                (0..soft.ncols()).fold(0, |b, k| if soft[(i, k)] > soft[(i, b)] { k } else { b })
            })
            .collect();
        Assignment { soft, hard }
    }

    /// Mean over rows of the largest weight (1: crisp states).
    pub fn mean_max_weight(&self) -> f64 {
        let n = self.hard.len();
        if n == 0 {
            return f64::NAN;
        }
        self.hard
            .iter()
            .enumerate()
            .map(|(i, &k)| self.soft[(i, k)])
            .sum::<f64>()
            / n as f64
    }

    /// Number of distinct hard states, i.e. inducing points that own at least one point.
    pub fn states_used(&self) -> usize {
        owners(&self.hard, self.soft.ncols())
    }
}

/// How many of `m` states own at least one of the rows' `hard` states.
fn owners(hard: &[usize], m: usize) -> usize {
    let mut used = vec![false; m];
    hard.iter().for_each(|&k| used[k] = true);
    used.iter().filter(|&&u| u).count()
}

/// Row `i`'s heaviest state of log weights `logp` (ties: the first) and its log weight.
fn heaviest(logp: MatRef<'_, f64>, i: usize) -> (usize, f64) {
    (0..logp.ncols())
        .map(|k| (k, logp[(i, k)]))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
}

/// States of the rows of q(X) in `p` (computed in log space, so far-away points still get a
/// proper distribution).
pub fn assign(p: &Params) -> Assignment {
    let logp = log_psi1(&psi_inputs(p));
    let (n, m) = (logp.nrows(), logp.ncols());
    let mut soft = Mat::<f64>::zeros(n, m);
    let mut hard = vec![0; n];
    for i in 0..n {
        let (best, top) = heaviest(logp.as_ref(), i);
        hard[i] = best;
        let total: f64 = (0..m).map(|k| (logp[(i, k)] - top).exp()).sum();
        for k in 0..m {
            soft[(i, k)] = (logp[(i, k)] - top).exp() / total;
        }
    }
    Assignment { soft, hard }
}

/// How many inducing points own a row's hard state in `p` — [`Assignment::states_used`] of
/// [`assign`], without the soft weights (the explorer counts it every few steps of a fit).
pub fn inducing_in_use(p: &Params) -> usize {
    let logp = log_psi1(&psi_inputs(p));
    let hard: Vec<usize> = (0..logp.nrows())
        .map(|i| heaviest(logp.as_ref(), i).0)
        .collect();
    owners(&hard, logp.ncols())
}

/// Smallest distance between two inducing points, measured in lengthscales:
/// min_{i<j} √(Σ_q ((z_iq − z_jq)/ℓ_q)²). Infinite for a single inducing point.
pub fn min_separation(z: MatRef<'_, f64>, lengthscales: &[f64]) -> f64 {
    pairwise_separations(z, lengthscales)
        .into_iter()
        .fold(f64::INFINITY, f64::min)
}

/// Inducing points with no latent mean `x` (rows × Q) within one lengthscale:
/// min_n √(Σ_q ((z_mq − x_nq)/ℓ_q)²) > 1. Such a point stands for no row — a cross a user
/// tuning M by eye should not count as a cluster centre.
pub fn away_from_rows(z: MatRef<'_, f64>, x: MatRef<'_, f64>, lengthscales: &[f64]) -> usize {
    (0..z.nrows())
        .filter(|&m| {
            (0..x.nrows()).all(|n| {
                let d2: f64 = lengthscales
                    .iter()
                    .enumerate()
                    .map(|(k, l)| ((z[(m, k)] - x[(n, k)]) / l).powi(2))
                    .sum();
                d2 > 1.0
            })
        })
        .count()
}

/// Mean pairwise distance between inducing points in lengthscales (NaN for M < 2).
pub fn mean_separation(z: MatRef<'_, f64>, lengthscales: &[f64]) -> f64 {
    let d = pairwise_separations(z, lengthscales);
    d.iter().sum::<f64>() / d.len() as f64
}

fn pairwise_separations(z: MatRef<'_, f64>, lengthscales: &[f64]) -> Vec<f64> {
    let m = z.nrows();
    let mut out = Vec::with_capacity(m * m.saturating_sub(1) / 2);
    for i in 0..m {
        for j in (i + 1)..m {
            let d2: f64 = lengthscales
                .iter()
                .enumerate()
                .map(|(k, l)| ((z[(i, k)] - z[(j, k)]) / l).powi(2))
                .sum();
            out.push(d2.sqrt());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_go_to_their_nearest_inducing_point() {
        let p = Params {
            x_mean: Mat::from_fn(4, 1, |i, _| [-2.1, -1.9, 1.8, 60.0][i]),
            x_var: Mat::from_fn(4, 1, |_, _| 0.01),
            z: Mat::from_fn(3, 1, |j, _| [-2.0, 2.0, 0.0][j]),
            kernel_variance: 1.0,
            lengthscales: vec![1.0],
            noise_variance: 0.1,
        };
        let a = assign(&p);
        assert_eq!(a.hard, vec![0, 0, 1, 1]);
        assert_eq!(a.states_used(), 2);
        assert_eq!(inducing_in_use(&p), 2);
        for i in 0..4 {
            let s: f64 = a.soft.row(i).iter().sum();
            assert!((s - 1.0).abs() < 1e-12);
        }
        // A point 58 lengthscales away still has a proper distribution.
        assert!(a.soft[(3, 1)] > 0.999);
        assert!((min_separation(p.z.as_ref(), &[0.5]) - 4.0).abs() < 1e-12);
        assert!((mean_separation(p.z.as_ref(), &[1.0]) - 8.0 / 3.0).abs() < 1e-12);
    }
}
