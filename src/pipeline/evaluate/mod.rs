//! The paper's results from a trained pipeline: task classification (Table I) with a direct
//! classifier beside it ([`classification`]), grasp-position likelihoods on a sphere per object
//! and task (Fig. 2, [`affordance`]), inducing-point separation with and without the prior
//! (Fig. 1, the streams' summaries here), and the learned structure against the declared one
//! ([`structure`]). The test rows enter the model once ([`rows`]) and every part reads their
//! states from there.

pub mod affordance;
pub mod classification;
pub mod rows;
pub mod structure;

use crate::bn::DiscreteData;
use crate::bn::score::Score;
use crate::dataset::Dataset;
use crate::pipeline::config::EvidenceMode;
use crate::pipeline::discrete::discretise;
use crate::pipeline::discretisers::{DiscretiserResult, Inputs, compare};
use crate::pipeline::model::{PipelineModel, QueryError, SeparationStats};
use crate::pipeline::recovery::{Recovery, recovery};
use affordance::affordance;
pub use affordance::{Affordance, ObjectAffordance, sphere_directions};
use classification::classify;
pub use classification::{Classification, Confusion, Variant};
pub use rows::{RowEvidence, row_evidence};
use rows::{discrete_states, row_states};
use serde::{Deserialize, Serialize};
pub use structure::{HeldOut, Structure};
use structure::{structure, true_network};

/// Fig. 1's numbers for one stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamSummary {
    pub name: String,
    pub group: String,
    pub with_prior: SeparationStats,
    pub without_prior: Option<SeparationStats>,
    pub auto_m: Option<crate::pipeline::model::AutoMCurve>,
    /// How Q was chosen (`latent = "auto"` on a stream of more than two columns).
    #[serde(default)]
    pub latent_choice: Option<crate::pipeline::model::LatentChoice>,
    /// The network's number of states of the stream, and the rule ("merged" or "inducing").
    #[serde(default)]
    pub states: usize,
    #[serde(default)]
    pub state_rule: String,
    /// Mean over training rows of the largest weight on the network's states.
    #[serde(default)]
    pub states_mean_max_weight: f64,
    /// How the number of states was chosen, when it was chosen from data.
    #[serde(default)]
    pub states_curve: Option<crate::pipeline::model::StatesCurve>,
    /// How the question then set it, for an evidence stream (`states.refine`).
    #[serde(default)]
    pub target_curve: Option<crate::pipeline::model::TargetCurve>,
    /// N·I(target; this stream's states | the target's other parents), nats
    /// (`target_information`), and BIC's charge for the edge.
    #[serde(default)]
    pub target_information: Option<f64>,
    #[serde(default)]
    pub target_edge_cost: Option<f64>,
    /// Columns constant on the training rows, which the GP-LVM set aside.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set_aside: Vec<String>,
}

/// Everything evaluated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub classification: Option<Classification>,
    pub affordance: Option<Affordance>,
    pub streams: Vec<StreamSummary>,
    pub structure: Structure,
    /// Against the data's truth, when it has one (a generated world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recovery: Option<Recovery>,
    /// The model's discretisation beside the paper's and two naive ones under the same search
    /// (`evaluate.discretisers`; [`crate::pipeline::discretisers`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub discretisers: Vec<DiscretiserResult>,
    /// The streams with missing cells, over every row of the data.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<MissingCells>,
    /// The model's question asked of its validation fold with hard and with soft evidence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub question_check: Option<crate::pipeline::model::QuestionCheck>,
}

/// A stream's missing cells: kept, never imputed (see [`crate::dataset`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissingCells {
    pub stream: String,
    pub cells: usize,
    /// Rows where the stream is missing altogether (unobserved in the network there).
    pub unobserved_rows: usize,
}

/// The streams of `data` with missing cells.
fn missing_cells(data: &Dataset) -> Vec<MissingCells> {
    (data.manifest.streams.iter().zip(&data.values))
        .enumerate()
        .filter_map(|(s, (spec, v))| {
            let cells = v.missing_cells();
            (cells > 0).then(|| MissingCells {
                stream: spec.name.clone(),
                cells,
                unobserved_rows: (0..data.rows).filter(|&r| !data.observed(s, r)).count(),
            })
        })
        .collect()
}

/// How much of the evaluation to compute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extent {
    /// Everything: what `latentbn run` reports.
    Full,
    /// What the explorer shows the moment a retrain is ready — Table I, the streams'
    /// summaries, the structure — without the other discretisers' searches, the other
    /// scores' networks (Table I's variants), Fig. 2's maps and the recovery against a
    /// generated world's truth, which a [`Extent::Full`] evaluation of the same model adds
    /// afterwards (its other parts are the same).
    Glance,
}

/// Evaluates a trained model on its dataset.
pub fn evaluate(model: &PipelineModel, data: &Dataset) -> Result<Evaluation, QueryError> {
    evaluate_to(model, data, Extent::Full, &|| true)
}

/// Evaluates a trained model on its dataset, to `extent`. `go_on` is asked between the parts
/// (and between the discretisers' searches): `false` stops with [`QueryError::Cancelled`], so
/// that a job evaluating in the background stops soon after it is cancelled.
pub fn evaluate_to(
    model: &PipelineModel,
    data: &Dataset,
    extent: Extent,
    go_on: &dyn Fn() -> bool,
) -> Result<Evaluation, QueryError> {
    let full = extent == Extent::Full;
    let check = || {
        if go_on() {
            Ok(())
        } else {
            Err(QueryError::Cancelled)
        }
    };
    let train = discretise(data, &data.train_rows(), &model.models, EvidenceMode::Hard);
    let test = &data.manifest.split.test;
    let all: Vec<usize> = (0..model.streams.len()).collect();
    let test_rows = (!test.is_empty())
        .then(|| row_states(model, data, test, &all))
        .transpose()?;
    let test_states = test_rows.as_deref().map(|st| discrete_states(model, st));
    let truth = true_network(model, data, &train);
    let missing = missing_cells(data);
    let discretisers = match &test_rows {
        Some(test) if full && model.config.evaluate.discretisers => {
            let inputs = Inputs {
                train: &train,
                test,
                truth: truth.as_ref().map(|t| t.parents.as_slice()),
            };
            compare(model, data, &inputs, go_on)?
        }
        _ => Vec::new(),
    };
    let test_rows = test_rows.as_deref().zip(test_states.as_ref());
    check()?;
    let classification = classify(model, data, &train, test_rows, truth.as_ref(), full)?;
    check()?;
    Ok(Evaluation {
        classification,
        affordance: if full { affordance(model, data)? } else { None },
        streams: streams(model, &train),
        structure: structure(model, data, test_states.as_ref(), truth.as_ref()),
        recovery: if full {
            recovery(model, data, &train)?
        } else {
            None
        },
        discretisers,
        missing,
        question_check: model.question_check.clone(),
    })
}

fn streams(model: &PipelineModel, train: &DiscreteData) -> Vec<StreamSummary> {
    let target = model.target();
    model
        .streams
        .iter()
        .zip(&model.models)
        .enumerate()
        .filter_map(|(v, (s, m))| {
            let info = target.map(|t| target_information(model, train, t, v));
            m.as_ref().map(|m| StreamSummary {
                name: s.name.clone(),
                group: s.group.clone(),
                with_prior: m.with_prior.clone(),
                without_prior: m.without_prior.clone(),
                auto_m: m.auto_m.clone(),
                latent_choice: m.latent_choice.clone(),
                states: m.k(),
                state_rule: m.rule_name().into(),
                states_mean_max_weight: m.assign_training().mean_max_weight(),
                states_curve: m.curves().0.cloned(),
                target_curve: m.curves().1.cloned(),
                target_information: info.map(|i| i.0),
                target_edge_cost: info.map(|i| i.1),
                set_aside: (m.gplvm.set_aside.iter())
                    .map(|c| s.columns[c.index].clone())
                    .collect(),
            })
        })
        .collect()
}

/// What a stream's states tell the target beyond the target's other parents in the learned
/// network (Z): N·I(target; states | Z) in nats, from the training states, and what BIC charges
/// for adding the stream to the target's family, ½ ln N · q_Z (K − 1)(r − 1). A stream whose
/// information is below its cost is one BIC leaves out.
fn target_information(
    model: &PipelineModel,
    train: &DiscreteData,
    target: usize,
    stream: usize,
) -> (f64, f64) {
    let z: Vec<usize> = model.network.parents[target]
        .iter()
        .copied()
        .filter(|&p| p != stream)
        .collect();
    let ll = |parents: &[usize]| Score::LogLikelihood.family(train, target, parents);
    let mut with = z.clone();
    with.push(stream);
    let n = train.total_weight();
    let q: usize = z.iter().map(|&p| train.vars[p].card()).product();
    let (k, r) = (train.vars[stream].card(), train.vars[target].card());
    (
        ll(&with) - ll(&z),
        0.5 * n.ln() * (q * (k - 1) * (r - 1)) as f64,
    )
}
