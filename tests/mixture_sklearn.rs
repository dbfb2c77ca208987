//! The latent mixture's EM against scikit-learn's GaussianMixture (its E-step, convergence test
//! and covariance estimator; means held fixed, and fitted): tests/fixtures/mixture/make_fixtures.py.

use faer::Mat;
use latentbn::mixture::{Mixture, MixtureOptions};
use serde_json::Value;

fn matrix(v: &Value) -> Mat<f64> {
    let rows = v.as_array().unwrap();
    let cols = rows[0].as_array().unwrap().len();
    Mat::from_fn(rows.len(), cols, |i, j| rows[i][j].as_f64().unwrap())
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs().max(1e-12),
        "{what}: {a} vs scikit-learn {b}"
    );
}

#[test]
fn em_with_fixed_and_fitted_means_matches_scikit_learn() {
    let text = include_str!("fixtures/mixture/cases.json");
    let fixtures: Value = serde_json::from_str(text).unwrap();
    for case in fixtures["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let (x, means) = (matrix(&case["x"]), matrix(&case["means"]));
        let opts = MixtureOptions {
            fit_means: case["fit_means"].as_bool().unwrap(),
            ..MixtureOptions::default()
        };
        let mix = Mixture::fit(x.as_ref(), means.as_ref(), &opts).unwrap();
        let fitted = matrix(&case["fitted_means"]);
        for k in 0..fitted.nrows() {
            for a in 0..fitted.ncols() {
                assert!(
                    (mix.means[(k, a)] - fitted[(k, a)]).abs()
                        <= 1e-9 * fitted[(k, a)].abs().max(1.0),
                    "{name}: mean {k}[{a}]: {} vs {}",
                    mix.means[(k, a)],
                    fitted[(k, a)]
                );
            }
        }
        assert_eq!(
            mix.iters as u64,
            case["iters"].as_u64().unwrap(),
            "{name}: iterations"
        );
        assert_eq!(
            mix.converged,
            case["converged"].as_bool().unwrap(),
            "{name}"
        );
        close(
            mix.lower_bound,
            case["lower_bound"].as_f64().unwrap(),
            1e-9,
            name,
        );
        for (k, w) in case["weights"].as_array().unwrap().iter().enumerate() {
            let w = w.as_f64().unwrap();
            // An unused component's weight is 10ε / N: compare absolutely.
            assert!(
                (mix.weights[k] - w).abs() <= 1e-9 * w.max(1e-9),
                "{name}: weight {k}: {} vs {w}",
                mix.weights[k]
            );
            for (t, c) in case["covariances"][k]
                .as_array()
                .unwrap()
                .iter()
                .enumerate()
            {
                close(
                    mix.covariances[k][t],
                    c.as_f64().unwrap(),
                    1e-9,
                    &format!("{name}: Σ_{k}[{t}]"),
                );
            }
        }
        let queries = matrix(&case["queries"]);
        for (i, s) in case["score_samples"].as_array().unwrap().iter().enumerate() {
            let row: Vec<f64> = (0..queries.ncols()).map(|j| queries[(i, j)]).collect();
            close(
                mix.log_density(&mix.weights, &row),
                s.as_f64().unwrap(),
                1e-9,
                &format!("{name}: log p(query {i})"),
            );
        }
    }
}
