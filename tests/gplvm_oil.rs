//! Fits on the three-phase oil flow benchmark (`tests/fixtures/oil`): the objective never
//! decreases across accepted optimiser steps, and the separation prior of eq. 6 pushes the
//! inducing points apart (in lengthscales, its metric) compared with the plain Bayesian GP-LVM.

use latentbn::gplvm::model::TrainOptions;
use latentbn::gplvm::{GplvmModel, SeparationPrior};
use latentbn::table::{NumericTable, read_numeric};
use std::ops::ControlFlow;

fn oil() -> NumericTable {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/oil/DataTrn.txt"
    );
    read_numeric(std::path::Path::new(path)).expect("the oil data in tests/fixtures/oil")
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

#[test]
fn the_objective_rises_monotonically_and_the_prior_separates_inducing_points() {
    let t = oil();
    let prior = SeparationPrior::default();
    let mut closest = (0.0, 0.0);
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
        // In the prior's own terms, every seed: less crowding.
        let (ca, cb) = (
            prior.crowding(with.params.z.as_ref(), &with.params.lengthscales),
            prior.crowding(without.params.z.as_ref(), &without.params.lengthscales),
        );
        assert!(
            ca < cb,
            "seed {seed}: crowding with prior {ca} vs without {cb}"
        );
        let (da, db) = (with.min_separation(), without.min_separation());
        closest = (closest.0 + da / 6.0, closest.1 + db / 6.0);
        // The prior costs little bound: within 10 % of the unregularised fit.
        assert!(with.fit.elbo > without.fit.elbo - 0.1 * without.fit.elbo.abs());
        eprintln!(
            "seed {seed}: min separation {da:.3} vs {db:.3} lengthscales; crowding {ca:.2} vs \
             {cb:.2}; bound {:.0} vs {:.0}",
            with.fit.elbo, without.fit.elbo
        );
    }
    // The closest pair, one pair of the 105, is not the prior's quantity: it is further apart
    // with the prior on average over the seeds (0.459 against 0.324 lengthscales; on five of
    // the six, seed 1 level at 0.450 / 0.450).
    assert!(
        closest.0 > closest.1 + 0.1,
        "mean closest inducing pair {} vs {} lengthscales",
        closest.0,
        closest.1
    );
}
