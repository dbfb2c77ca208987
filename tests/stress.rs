//! Numerics under stress (issue 8): inputs that break naive implementations either work
//! (jitter, as GPy) or fail with a clear message — never a NaN passed on.

use faer::Mat;
use latentbn::bn::DiscreteData;
use latentbn::bn::estimate::{Estimator, fit_parameters};
use latentbn::bn::evidence::Evidence;
use latentbn::bn::jtree::JunctionTree;
use latentbn::bn::score::Score;
use latentbn::bn::search::{SearchOptions, hill_climb};
use latentbn::gplvm::model::TrainOptions;
use latentbn::gplvm::{GplvmModel, Observations, Params, bound_and_gradient};
use std::ops::ControlFlow;

fn params(n: usize, q: usize, m: usize) -> Params {
    Params {
        x_mean: Mat::from_fn(n, q, |i, k| ((i * 3 + k) as f64 * 0.7).sin()),
        x_var: Mat::from_fn(n, q, |_, _| 0.2),
        z: Mat::from_fn(m, q, |j, k| ((j * 5 + k) as f64 * 1.3).cos()),
        kernel_variance: 1.0,
        lengthscales: vec![1.0; q],
        noise_variance: 0.1,
    }
}

fn finite(p: &Params) -> bool {
    let all = |m: &Mat<f64>| (0..m.nrows()).all(|i| (0..m.ncols()).all(|j| m[(i, j)].is_finite()));
    all(&p.x_mean)
        && all(&p.x_var)
        && all(&p.z)
        && p.kernel_variance.is_finite()
        && p.noise_variance.is_finite()
        && p.lengthscales.iter().all(|l| l.is_finite())
}

#[test]
fn duplicated_inducing_points_tiny_noise_and_huge_lengthscales_stay_finite() {
    let y = Observations::new(Mat::from_fn(20, 3, |i, j| ((i + j) as f64 * 0.4).sin()));
    let mut dup = params(20, 2, 5);
    for k in 0..2 {
        dup.z[(3, k)] = dup.z[(1, k)];
    }
    let mut tiny = params(20, 2, 5);
    tiny.noise_variance = 1e-12;
    let mut huge = params(20, 2, 5);
    huge.lengthscales = vec![1e6, 1e6];
    for (name, p) in [
        ("duplicated Z", dup),
        ("tiny noise", tiny),
        ("huge lengthscales", huge),
    ] {
        let (b, g) = bound_and_gradient(&y, &p).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(b.elbo().is_finite(), "{name}: bound {}", b.elbo());
        assert!(finite(&g), "{name}: a gradient is not finite");
    }
}

#[test]
fn a_fit_on_duplicated_rows_works() {
    let base = Mat::from_fn(15, 3, |i, j| ((i * 2 + j) as f64 * 0.3).cos());
    let values = Mat::from_fn(45, 3, |i, j| base[(i % 15, j)]);
    let opts = TrainOptions {
        latent_dim: 2,
        inducing: 6,
        max_iters: 100,
        seed: 0,
        prior: None,
        standardise: true,
        fit_rows: None,
    };
    let cols = vec!["a".into(), "b".into(), "c".into()];
    let m = GplvmModel::train(cols, values.as_ref(), &opts, |_| ControlFlow::Continue(())).unwrap();
    assert!(m.fit.elbo.is_finite() && finite(&m.params));
    // Rows that are equal get the same state.
    let a = m.assign_training();
    let same = (0..15)
        .filter(|&i| a.hard[i] == a.hard[i + 15] && a.hard[i] == a.hard[i + 30])
        .count();
    assert!(same >= 13, "{same} of 15 duplicated rows share their state");
}

#[test]
fn a_single_state_discrete_stream_learns_and_answers() {
    let text = "a,b,c\nx,k,p\ny,k,q\nx,k,p\ny,k,p\nx,k,q\n";
    let data = DiscreteData::parse_csv(text, "s.csv").unwrap();
    assert_eq!(data.vars[1].states, vec!["k"]);
    let r = hill_climb(&data, &SearchOptions::new(Score::Bic)).unwrap();
    assert!(r.score.is_finite());
    let net = fit_parameters(&data, &r.parents, Estimator::Bdeu(5.0), "n");
    net.validate().unwrap();
    let jt = JunctionTree::new(&net);
    let b = jt.query(&[(1, Evidence::Hard(0))]).unwrap();
    assert_eq!(b.marginal(&jt, 1), vec![1.0]);
    assert!(b.log_evidence().abs() < 1e-12);
    for score in [Score::Bdeu(10.0), Score::K2, Score::Aic] {
        assert!(score.family(&data, 1, &[0]).is_finite());
    }
}
