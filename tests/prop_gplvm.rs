//! Property tests of the GP-LVM bound at random parameters (issue 8): invariance to permuting
//! data rows (with their q(x_n)) and inducing points, and analytic gradients against central
//! finite differences.

use faer::Mat;
use latentbn::gplvm::{Observations, Params, bound, bound_and_gradient};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};

/// Random data and parameters with inducing points spread out (so that Kmm is well
/// conditioned and finite differences are meaningful).
fn problem(n: usize, d: usize, q: usize, m: usize, seed: u64) -> (Mat<f64>, Params) {
    let mut rng = StdRng::seed_from_u64(seed);
    let y = Mat::from_fn(n, d, |_, _| rng.random_range(-2.0..2.0));
    let lengthscales: Vec<f64> = (0..q).map(|_| rng.random_range(0.8..2.5)).collect();
    let mut z = Mat::<f64>::zeros(m, q);
    let mut placed = 0;
    // A box wide enough for m points 0.84 lengthscales apart in q dimensions.
    let spread = 2.0 * 2.5 * (m as f64).powf(1.0 / q as f64);
    while placed < m {
        let cand: Vec<f64> = (0..q).map(|_| rng.random_range(-spread..spread)).collect();
        let far = (0..placed).all(|i| {
            (0..q)
                .map(|k| ((cand[k] - z[(i, k)]) / lengthscales[k]).powi(2))
                .sum::<f64>()
                > 0.7
        });
        if far {
            (0..q).for_each(|k| z[(placed, k)] = cand[k]);
            placed += 1;
        }
    }
    let p = Params {
        x_mean: Mat::from_fn(n, q, |_, _| rng.random_range(-1.5..1.5)),
        x_var: Mat::from_fn(n, q, |_, _| rng.random_range(0.05..0.8)),
        z,
        kernel_variance: rng.random_range(0.3..2.0),
        lengthscales,
        noise_variance: rng.random_range(0.05..1.0),
    };
    (y, p)
}

fn permute_rows(m: &Mat<f64>, perm: &[usize]) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(perm[i], j)])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn bound_is_invariant_to_permuting_rows_and_inducing_points(
        n in 3usize..40, d in 1usize..5, q in 1usize..4, m in 2usize..7, seed in any::<u64>()
    ) {
        let (y, p) = problem(n, d, q, m, seed);
        let base = bound(&Observations::new(y.clone()), &p).unwrap().elbo();
        let mut rng = StdRng::seed_from_u64(seed ^ 1);
        let mut rows: Vec<usize> = (0..n).collect();
        rows.shuffle(&mut rng);
        let mut ind: Vec<usize> = (0..m).collect();
        ind.shuffle(&mut rng);
        let permuted = Params {
            x_mean: permute_rows(&p.x_mean, &rows),
            x_var: permute_rows(&p.x_var, &rows),
            z: permute_rows(&p.z, &ind),
            ..p.clone()
        };
        let other = bound(&Observations::new(permute_rows(&y, &rows)), &permuted).unwrap().elbo();
        prop_assert!((other - base).abs() <= 1e-10 * base.abs(), "{base} vs {other}");
    }

    #[test]
    fn gradients_match_finite_differences_at_random_parameters(
        n in 3usize..12, d in 1usize..4, q in 1usize..3, m in 2usize..5, seed in any::<u64>()
    ) {
        let (y, p) = problem(n, d, q, m, seed);
        let obs = Observations::new(y);
        let (_, g) = bound_and_gradient(&obs, &p).unwrap();
        let f = |p: &Params| bound(&obs, p).unwrap().elbo();
        // Five-point differences on a few coordinates of each kind.
        let check = |analytic: f64, set: &dyn Fn(&mut Params, f64), x0: f64| -> Result<(), TestCaseError> {
            let h = 1e-4 * x0.abs().max(0.1);
            let at = |x: f64| {
                let mut a = p.clone();
                set(&mut a, x);
                f(&a)
            };
            let fd = (at(x0 - 2.0 * h) - 8.0 * at(x0 - h) + 8.0 * at(x0 + h) - at(x0 + 2.0 * h)) / (12.0 * h);
            prop_assert!((analytic - fd).abs() <= 1e-6 * fd.abs().max(1.0), "analytic {analytic} fd {fd}");
            Ok(())
        };
        let (i, k, j) = (n / 2, q - 1, m - 1);
        check(g.x_mean[(i, k)], &|p, x| p.x_mean[(i, k)] = x, p.x_mean[(i, k)])?;
        check(g.x_var[(i, k)], &|p, x| p.x_var[(i, k)] = x, p.x_var[(i, k)])?;
        check(g.z[(j, k)], &|p, x| p.z[(j, k)] = x, p.z[(j, k)])?;
        check(g.lengthscales[k], &|p, x| p.lengthscales[k] = x, p.lengthscales[k])?;
        check(g.kernel_variance, &|p, x| p.kernel_variance = x, p.kernel_variance)?;
        check(g.noise_variance, &|p, x| p.noise_variance = x, p.noise_variance)?;
    }
}
