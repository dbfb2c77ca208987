//! Fits on the three-phase oil flow benchmark (`../shared/data/oil`): the objective never
//! decreases across accepted optimiser steps, and the separation prior of eq. 6 pushes the
//! inducing points apart compared with the plain Bayesian GP-LVM.

use latentbn::gplvm::model::TrainOptions;
use latentbn::gplvm::{GplvmModel, SeparationPrior};
use latentbn::table::read_numeric;
use std::ops::ControlFlow;

fn oil() -> latentbn::table::NumericTable {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/oil/DataTrn.txt"
    );
    read_numeric(std::path::Path::new(path)).expect("the oil data in ../shared/data/oil")
}

fn train(prior: Option<SeparationPrior>, objective: &mut Vec<f64>) -> GplvmModel {
    let t = oil();
    let opts = TrainOptions {
        latent_dim: 2,
        inducing: 15,
        max_iters: 300,
        seed: 1,
        prior,
        standardise: true,
    };
    GplvmModel::train(t.columns, t.values.as_ref(), &opts, |p| {
        objective.push(p.elbo + p.log_prior);
        ControlFlow::Continue(())
    })
    .unwrap()
}

#[test]
fn the_objective_rises_monotonically_and_the_prior_separates_inducing_points() {
    let mut with_obj = Vec::new();
    let with = train(Some(SeparationPrior::default()), &mut with_obj);
    let mut without_obj = Vec::new();
    let without = train(None, &mut without_obj);
    for obj in [&with_obj, &without_obj] {
        assert!(obj.len() >= 100, "only {} iterations", obj.len());
        for w in obj.windows(2) {
            assert!(w[1] >= w[0], "objective fell from {} to {}", w[0], w[1]);
        }
    }
    // Training moved far from the PCA start.
    assert!(without.fit.elbo > without.fit.trace[0] + 1000.0);
    let (a, b) = (with.min_separation(), without.min_separation());
    assert!(
        a > b,
        "min separation with prior {a} vs without {b} (lengthscales)"
    );
    // The quantity the prior penalises, D(U) = Σ_{i≠j} k_u(u_i, u_j), is lower with it.
    let prior = SeparationPrior::default();
    let (ca, cb) = (
        prior.crowding(with.params.z.as_ref()),
        prior.crowding(without.params.z.as_ref()),
    );
    assert!(ca < cb, "crowding with prior {ca} vs without {cb}");
    eprintln!(
        "min separation {a:.4} vs {b:.4} lengthscales; mean {:.4} vs {:.4}; crowding {ca:.4} vs {cb:.4}; \
         bound {:.2} vs {:.2}",
        with.mean_separation(),
        without.mean_separation(),
        with.fit.elbo,
        without.fit.elbo
    );
    // The prior costs little bound: within 10 % of the unregularised fit.
    assert!(with.fit.elbo > without.fit.elbo - 0.1 * without.fit.elbo.abs());
}
