//! Automatic relevance determination: which latent dimensions a fit uses.
//!
//! The ARD RBF kernel has a lengthscale ℓ_q per latent dimension; the Bayesian GP-LVM's bound
//! switches a dimension off by growing ℓ_q until the function no longer varies along it
//! (Titsias & Lawrence 2010, §5: fit with more dimensions than needed and read off the ones
//! kept). How much a dimension is used depends on the rows' spread in it too, so its
//! relevance is ρ_q = var_n(μ_nq) / ℓ_q² — the squared number of lengthscales the rows'
//! latent means span along it.

use super::params::Params;

/// A dimension is kept when its relevance is at least this fraction of the largest: the
/// function varies across the rows' spread in it at least a twentieth as much, in squared
/// lengthscales, as along the most relevant dimension (docs/method.md, *Latent dimension*).
pub const KEEP_FRACTION: f64 = 0.05;

/// Each latent dimension's relevance ρ_q = var_n(μ_nq) / ℓ_q² over the rows of `params`.
pub fn relevance(params: &Params) -> Vec<f64> {
    let n = params.n().max(1) as f64;
    (0..params.q())
        .map(|q| {
            let col = params.x_mean.col(q);
            let mean = col.iter().sum::<f64>() / n;
            let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
            var / params.lengthscales[q].powi(2)
        })
        .collect()
}

/// The relevances relative to the largest, most relevant first: what a report shows, and
/// what [`kept`] counts.
pub fn ranked(params: &Params) -> Vec<f64> {
    let mut r = relevance(params);
    let top = r.iter().copied().fold(0.0, f64::max);
    r.sort_by(|a, b| b.total_cmp(a));
    r.iter_mut().for_each(|v| *v /= top);
    r
}

/// How many dimensions have relevance at least [`KEEP_FRACTION`] of the largest.
pub fn kept(relevance: &[f64]) -> usize {
    let top = relevance.iter().copied().fold(0.0, f64::max);
    relevance
        .iter()
        .filter(|&&r| r >= KEEP_FRACTION * top)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn params(x_mean: Mat<f64>, lengthscales: Vec<f64>) -> Params {
        let (n, q) = (x_mean.nrows(), x_mean.ncols());
        Params {
            x_mean,
            x_var: Mat::from_fn(n, q, |_, _| 1.0),
            z: Mat::zeros(2, q),
            kernel_variance: 1.0,
            lengthscales,
            noise_variance: 0.1,
        }
    }

    /// ρ_q is the population variance of the means over ℓ_q², and the rule keeps those at
    /// or above a twentieth of the largest.
    #[test]
    fn relevance_is_spread_over_squared_lengthscale() {
        // Column 0: ±2 (variance 4), column 1: ±1 (1), column 2: ±1 (1).
        let x = Mat::from_fn(4, 3, |i, j| {
            let s = if i % 2 == 0 { 1.0 } else { -1.0 };
            if j == 0 { 2.0 * s } else { s }
        });
        let r = relevance(&params(x, vec![1.0, 2.0, 10.0]));
        let want = [4.0, 0.25, 0.01];
        for (a, b) in r.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
        // 0.25 ≥ 0.05 · 4 = 0.2 is kept, 0.01 is not.
        assert_eq!(kept(&r), 2);
        // Ranked: relative to the largest, most relevant first; the count is the same.
        let ranked = ranked(&params(
            Mat::from_fn(4, 3, |i, j| {
                let s = if i % 2 == 0 { 1.0 } else { -1.0 };
                if j == 1 { 2.0 * s } else { s }
            }),
            vec![2.0, 1.0, 10.0],
        ));
        assert_eq!(ranked, vec![1.0, 0.0625, 0.0025]);
        assert_eq!(kept(&ranked), 2);
        assert_eq!(kept(&[1.0, 0.05, 0.049_999]), 2);
        assert_eq!(kept(&[3.0]), 1);
    }
}
