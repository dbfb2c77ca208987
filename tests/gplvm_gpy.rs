//! The bound and every gradient agree with GPy 1.15 to 1e-6 relative on golden fixtures made by
//! `tests/fixtures/gplvm/make_fixtures.py`.

use latentbn::gplvm::{Observations, Params, bound_and_gradient};
use latentbn::serde_mat::from_rows;
use serde::Deserialize;

#[derive(Deserialize)]
struct Case {
    name: String,
    y: Vec<Vec<f64>>,
    params: Params,
    elbo: f64,
    gradient: Params,
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-3)
}

/// Every entry within 1e-6 of GPy's, relative to the largest entry of its block; a block whose
/// entries are all near zero (an inducing input at a stationary point, say) is judged on 1 % of
/// the whole gradient's scale, since there both codes only see round-off amplified by Kmm's
/// conditioning.
fn assert_all_close(what: &str, ours: &[f64], gpy: &[f64], global: f64) {
    assert_eq!(ours.len(), gpy.len(), "{what}: length");
    let scale = gpy.iter().fold(1e-2 * global, |s, v| s.max(v.abs()));
    for (i, (a, b)) in ours.iter().zip(gpy).enumerate() {
        let err = (a - b).abs() / scale;
        assert!(err < 1e-6, "{what}[{i}]: ours {a} GPy {b} (rel {err:e})");
    }
}

fn flat(m: &faer::Mat<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| m[(i, j)])
        .collect()
}

#[test]
fn bound_and_gradients_match_gpy() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/gplvm");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let case: Case = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        // GPy's constant jitter on Kmm (the model's adds 1e-6 σ_f², `gplvm::bound::Jitter`).
        let obs = Observations::new(from_rows(&case.y).unwrap()).with_gpy_jitter();
        let (b, g) = bound_and_gradient(&obs, &case.params).unwrap();
        let name = &case.name;
        assert!(
            rel(b.elbo(), case.elbo) < 1e-6,
            "{name}: elbo {} GPy {}",
            b.elbo(),
            case.elbo
        );
        let gp = &case.gradient;
        let global = flat(&gp.x_mean)
            .into_iter()
            .chain(flat(&gp.x_var))
            .chain(flat(&gp.z))
            .chain(gp.lengthscales.iter().copied())
            .chain([gp.kernel_variance, gp.noise_variance])
            .fold(0.0_f64, |s, v| s.max(v.abs()));
        assert_all_close(
            &format!("{name} x_mean"),
            &flat(&g.x_mean),
            &flat(&gp.x_mean),
            global,
        );
        assert_all_close(
            &format!("{name} x_var"),
            &flat(&g.x_var),
            &flat(&gp.x_var),
            global,
        );
        assert_all_close(&format!("{name} z"), &flat(&g.z), &flat(&gp.z), global);
        assert_all_close(
            &format!("{name} lengthscales"),
            &g.lengthscales,
            &gp.lengthscales,
            global,
        );
        assert_all_close(
            &format!("{name} kernel_variance"),
            &[g.kernel_variance],
            &[gp.kernel_variance],
            global,
        );
        assert_all_close(
            &format!("{name} noise_variance"),
            &[g.noise_variance],
            &[gp.noise_variance],
            global,
        );
        seen += 1;
    }
    assert!(seen >= 5, "expected at least 5 GPy fixtures, found {seen}");
}
