//! The learned structure against the declared one: its edges, the SHD between CPDAGs, and
//! which of the two predicts the test rows better over the same states.

use crate::bn::cpdag::shd;
use crate::bn::estimate::{Estimator, fit_parameters_with, log_likelihood};
use crate::bn::{DiscreteData, Network};
use crate::dataset::Dataset;
use crate::pipeline::model::PipelineModel;
use serde::{Deserialize, Serialize};

/// The learned structure, and its distance to the true one when the data has it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Structure {
    pub edges: Vec<(String, String)>,
    pub true_edges: Vec<(String, String)>,
    /// Structural Hamming distance between the CPDAGs.
    pub shd: Option<usize>,
    pub search: String,
    /// Mean ln p(row) of the test rows (every stream at its hard state) under the learned
    /// network and under the generator's structure fitted on the same training states as the
    /// model's CPTs: which of the two the data prefer, whatever the SHD between them.
    #[serde(default)]
    pub test_log_likelihood: Option<HeldOut>,
}

/// Mean held-out log-likelihood per row of the learned and the true structure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldOut {
    pub learned: f64,
    pub truth: f64,
}

/// The generator's true structure over the model's streams, when the data has one, with its
/// CPTs fitted on the training states as the model's are (Table I's truth row and the
/// structure's held-out check).
pub(super) fn true_network(
    model: &PipelineModel,
    data: &Dataset,
    train: &DiscreteData,
) -> Option<Network> {
    let edges = &data.manifest.structure;
    if edges.is_empty() {
        return None;
    }
    let mut truth = vec![Vec::new(); model.streams.len()];
    for (p, c) in edges {
        if let (Ok(p), Ok(c)) = (model.stream(p), model.stream(c)) {
            truth[c].push(p);
        }
    }
    truth.iter_mut().for_each(|ps| ps.sort_unstable());
    let est = Estimator::Bdeu(model.config.bn.parameter_ess);
    Some(fit_parameters_with(train, &truth, est, model.rows, "truth"))
}

pub(super) fn structure(
    model: &PipelineModel,
    data: &Dataset,
    test_states: Option<&DiscreteData>,
    truth: Option<&Network>,
) -> Structure {
    let names: Vec<&str> = model.streams.iter().map(|s| s.name.as_str()).collect();
    let edges = model
        .network
        .edges()
        .into_iter()
        .map(|(p, c)| (names[p].to_string(), names[c].to_string()))
        .collect();
    let test_log_likelihood = truth.zip(test_states).map(|(truth, states)| HeldOut {
        learned: mean_log_likelihood(&model.network, states),
        truth: mean_log_likelihood(truth, states),
    });
    Structure {
        edges,
        true_edges: data.manifest.structure.clone(),
        shd: truth.map(|t| shd(&model.network.parents, &t.parents)),
        search: model.search.clone(),
        test_log_likelihood,
    }
}

/// Mean ln p(row) over the rows of `states` that observe every stream.
pub(super) fn mean_log_likelihood(net: &Network, states: &DiscreteData) -> f64 {
    let rows = states.complete_rows(0..states.n_rows());
    log_likelihood(net, states, &rows) / rows.len().max(1) as f64
}
