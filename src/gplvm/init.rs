//! GPy's initialisation of a Bayesian GP-LVM (`GPy.util.initialization.initialize_latent('PCA')`
//! and `BayesianGPLVM.__init__`).
//!
//! Means: PCA projections of the column-standardised data, each latent column then standardised
//! (columns beyond the data dimension are standard normal); variances S ~ U(0, 0.1); inducing
//! inputs a random subset of the means; lengthscales 1/fracs with fracs the PCA eigenvalue
//! fractions scaled so the largest is 1; σ_f² = 1 and σ² = 1.

use super::params::Params;
use super::standardise::Standardisation;
use faer::{Mat, MatRef, Side};
use rand::Rng;
use rand::seq::SliceRandom;
use rand_distr::StandardNormal;

/// GPy's PCA initialisation for Q latent dimensions and M inducing points (M ≤ N).
pub fn pca_init(y: MatRef<'_, f64>, q: usize, m: usize, rng: &mut impl Rng) -> Params {
    let (n, d) = (y.nrows(), y.ncols());
    // A missing cell (NaN) starts the projection at its column's observed mean: for the
    // starting point only, the fit's bound skips it.
    let col_mean: Vec<f64> = (0..d)
        .map(|j| {
            let seen = || y.col(j).iter().copied().filter(|v| !v.is_nan());
            seen().sum::<f64>() / seen().count().max(1) as f64
        })
        .collect();
    let ys = Mat::from_fn(n, d, |i, j| {
        let v = y[(i, j)];
        if v.is_nan() { col_mean[j] } else { v }
    });
    let ys = standardise_columns(ys);
    let cov = ys.transpose() * &ys * (1.0 / n as f64);
    let evd = cov
        .self_adjoint_eigen(Side::Lower)
        .expect("eigendecomposition of a symmetric covariance");
    let (vals, vecs) = (evd.S(), evd.U());
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    let total: f64 = (0..d)
        .map(|i| vals[i].max(0.0))
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let kept = q.min(d);
    let mut x = Mat::from_fn(n, q, |_, _| rng.sample::<f64, _>(StandardNormal));
    for (k, &e) in order.iter().take(kept).enumerate() {
        for i in 0..n {
            x[(i, k)] = (0..d).map(|j| ys[(i, j)] * vecs[(j, e)]).sum();
        }
    }
    let x = standardise_columns(x);
    let mut fracs: Vec<f64> = order
        .iter()
        .take(kept)
        .map(|&e| vals[e].max(0.0) / total)
        .collect();
    let smallest = fracs.last().copied().unwrap_or(1.0);
    fracs.resize(q, smallest);
    let largest = fracs
        .iter()
        .copied()
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let lengthscales = fracs
        .iter()
        .map(|f| largest / f.max(1e-6 * largest))
        .collect();
    let x_var = Mat::from_fn(n, q, |_, _| 0.1 * (1.0 - rng.random::<f64>()));
    let mut rows: Vec<usize> = (0..n).collect();
    rows.shuffle(rng);
    let z = Mat::from_fn(m, q, |j, k| x[(rows[j], k)]);
    Params {
        x_mean: x,
        x_var,
        z,
        kernel_variance: 1.0,
        lengthscales,
        noise_variance: 1.0,
    }
}

/// Columns shifted to mean 0 and scaled to unit (population) standard deviation; constant
/// columns are only centred.
fn standardise_columns(mut x: Mat<f64>) -> Mat<f64> {
    let stats = Standardisation::of(x.as_ref());
    for j in 0..x.ncols() {
        let (mean, sd) = (stats.mean[j], stats.sd[j]);
        let scale = if sd > 0.0 { 1.0 / sd } else { 1.0 };
        x.col_mut(j)
            .iter_mut()
            .for_each(|v| *v = (*v - mean) * scale);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn recovers_the_principal_direction_and_follows_gpy_conventions() {
        let mut rng = StdRng::seed_from_u64(3);
        // Data on a line in 3-D plus small noise: one dominant component.
        let y = Mat::from_fn(200, 3, |i, j| {
            let t = i as f64 / 20.0;
            t * [1.0, -2.0, 0.5][j] + 0.01 * ((i * 7 + j * 3) % 11) as f64
        });
        let p = pca_init(y.as_ref(), 2, 10, &mut rng);
        p.validate().unwrap();
        // Standardised latent columns.
        for k in 0..2 {
            let mean: f64 = p.x_mean.col(k).iter().sum::<f64>() / 200.0;
            let var: f64 = p.x_mean.col(k).iter().map(|v| v * v).sum::<f64>() / 200.0;
            assert!(mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-12);
        }
        // The first latent dimension is t (up to sign and scale): correlation ±1.
        let tm = 99.5;
        let st = ((0..200).map(|i| (i as f64 - tm).powi(2)).sum::<f64>() / 200.0).sqrt();
        let corr: f64 = (0..200)
            .map(|i| p.x_mean[(i, 0)] * (i as f64 - tm) / st)
            .sum::<f64>()
            / 200.0;
        assert!(corr.abs() > 0.999, "correlation {corr}");
        assert_eq!(p.lengthscales[0], 1.0);
        assert!(p.lengthscales[1] > 10.0);
        assert!((0..200).all(|i| p.x_var[(i, 0)] > 0.0 && p.x_var[(i, 0)] <= 0.1));
        // Z rows are rows of the means.
        for j in 0..10 {
            assert!(
                (0..200)
                    .any(|i| p.x_mean[(i, 0)] == p.z[(j, 0)] && p.x_mean[(i, 1)] == p.z[(j, 1)])
            );
        }
        assert_eq!((p.kernel_variance, p.noise_variance), (1.0, 1.0));
    }
}
