//! Fits on the three-phase oil flow benchmark (`../shared/data/oil`): the objective never
//! decreases across accepted optimiser steps, and the separation prior of eq. 6 pushes the
//! inducing points apart compared with the plain Bayesian GP-LVM.

use latentbn::gplvm::model::TrainOptions;
use latentbn::gplvm::{GplvmModel, SeparationPrior};
use latentbn::table::{NumericTable, read_numeric};
use std::ops::ControlFlow;

fn oil() -> NumericTable {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/oil/DataTrn.txt"
    );
    read_numeric(std::path::Path::new(path)).expect("the oil data in ../shared/data/oil")
}

/// Q = 2, M = 15, 300 iterations (Fig. 1's setting), recording the objective after each step.
fn train(
    t: &NumericTable,
    seed: u64,
    prior: Option<SeparationPrior>,
    objective: &mut Vec<f64>,
) -> GplvmModel {
    let opts = TrainOptions {
        latent_dim: 2,
        inducing: 15,
        max_iters: 300,
        seed,
        prior,
        standardise: true,
        fit_rows: None,
    };
    GplvmModel::train(t.columns.clone(), t.values.as_ref(), &opts, |p| {
        objective.push(p.elbo + p.log_prior);
        ControlFlow::Continue(())
    })
    .unwrap()
}

/// Smallest Euclidean distance between inducing points in latent units (the prior's metric).
fn min_latent_distance(m: &GplvmModel) -> f64 {
    let z = &m.params.z;
    let mut best = f64::INFINITY;
    for i in 0..z.nrows() {
        for j in (i + 1)..z.nrows() {
            let d: f64 = (0..z.ncols())
                .map(|k| (z[(i, k)] - z[(j, k)]).powi(2))
                .sum();
            best = best.min(d.sqrt());
        }
    }
    best
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    0.5 * (v[(n - 1) / 2] + v[n / 2])
}

#[test]
fn the_objective_rises_monotonically_and_the_prior_separates_inducing_points() {
    let t = oil();
    let prior = SeparationPrior::default();
    let (mut with_ell, mut without_ell) = (Vec::new(), Vec::new());
    for seed in 0..6 {
        let mut with_obj = Vec::new();
        let with = train(&t, seed, Some(prior), &mut with_obj);
        let mut without_obj = Vec::new();
        let without = train(&t, seed, None, &mut without_obj);
        for obj in [&with_obj, &without_obj] {
            assert!(
                obj.len() >= 100,
                "seed {seed}: only {} iterations",
                obj.len()
            );
            for w in obj.windows(2) {
                assert!(
                    w[1] >= w[0],
                    "seed {seed}: objective fell from {} to {}",
                    w[0],
                    w[1]
                );
            }
        }
        // Training moved far from the PCA start.
        assert!(without.fit.elbo > without.fit.trace[0] + 1000.0);
        // In the prior's own terms, every seed: less crowding, closest pair further apart.
        let (ca, cb) = (
            prior.crowding(with.params.z.as_ref()),
            prior.crowding(without.params.z.as_ref()),
        );
        assert!(
            ca < cb,
            "seed {seed}: crowding with prior {ca} vs without {cb}"
        );
        let (da, db) = (min_latent_distance(&with), min_latent_distance(&without));
        assert!(
            da > db,
            "seed {seed}: closest inducing pair {da} vs {db} latent units"
        );
        // The prior costs little bound: within 10 % of the unregularised fit.
        assert!(with.fit.elbo > without.fit.elbo - 0.1 * without.fit.elbo.abs());
        eprintln!(
            "seed {seed}: min separation {:.3} vs {:.3} lengthscales, {da:.3} vs {db:.3} latent units; \
             crowding {ca:.2} vs {cb:.2}; bound {:.0} vs {:.0}",
            with.min_separation(),
            without.min_separation(),
            with.fit.elbo,
            without.fit.elbo
        );
        with_ell.push(with.min_separation());
        without_ell.push(without.min_separation());
    }
    // In lengthscale units (the number users tune M by) the lengthscales move too, so compare
    // the median over seeds.
    let (a, b) = (median(with_ell), median(without_ell));
    assert!(
        a > b,
        "median min separation with prior {a} vs without {b} lengthscales"
    );
}
