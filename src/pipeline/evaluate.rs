//! The paper's results from a trained pipeline: task classification (Table I) with a direct
//! classifier beside it, grasp-position likelihoods on a sphere per object and task (Fig. 2),
//! inducing-point separation with and without the prior (Fig. 1), and the learned structure.

use super::config::{EvidenceMode, ScoreName};
use super::discretisers::{DiscretiserResult, Inputs, compare};
use super::model::{PipelineModel, QueryError, SeparationStats};
use super::recovery::{Recovery, recovery};
use super::train::{argmax, discretise, learn_structure, rows_of, score_candidates};
use crate::bn::cpdag::shd;
use crate::bn::estimate::{Estimator, Rows, fit_parameters_with, log_likelihood};
use crate::bn::inference::Engine;
use crate::bn::jtree::Evidence;
use crate::bn::score::Score;
use crate::bn::{DiscreteData, Network};
use crate::dataset::{Dataset, MISSING, StreamValues};
use faer::Mat;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Concentration of the von Mises–Fisher kernel that smooths sampled directions on the sphere
/// (κ = 12: a kernel about 17° wide).
const KAPPA: f64 = 12.0;

/// A confusion matrix: rows the true class, columns the predicted one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confusion {
    pub counts: Vec<Vec<usize>>,
    pub accuracy_per_class: Vec<f64>,
    pub accuracy: f64,
    /// Mean over the rows of ln p(true class | evidence), for a probabilistic classifier.
    #[serde(default)]
    pub mean_log_likelihood: Option<f64>,
}

impl Confusion {
    /// Argmax classification of posteriors (`posteriors[i]` over the classes of row i).
    pub(super) fn of_posteriors(truth: &[usize], posteriors: &[Vec<f64>], classes: usize) -> Self {
        let predicted: Vec<usize> = posteriors.iter().map(|p| argmax(p)).collect();
        let ll = truth
            .iter()
            .zip(posteriors)
            .map(|(&t, p)| p[t].max(1e-300).ln())
            .sum::<f64>()
            / truth.len().max(1) as f64;
        Confusion {
            mean_log_likelihood: Some(ll),
            ..Confusion::of(truth, &predicted, classes)
        }
    }

    fn of(truth: &[usize], predicted: &[usize], classes: usize) -> Self {
        let mut counts = vec![vec![0; classes]; classes];
        for (&t, &p) in truth.iter().zip(predicted) {
            counts[t][p] += 1;
        }
        let accuracy_per_class = counts
            .iter()
            .enumerate()
            .map(|(i, row)| row[i] as f64 / row.iter().sum::<usize>().max(1) as f64)
            .collect();
        let right = (0..classes).map(|i| counts[i][i]).sum::<usize>();
        Confusion {
            counts,
            accuracy_per_class,
            accuracy: right as f64 / truth.len().max(1) as f64,
            mean_log_likelihood: None,
        }
    }
}

/// Table I: classification of the target from the evidence streams on the test split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    pub target: String,
    pub classes: Vec<String>,
    pub evidence: Vec<String>,
    pub test_rows: usize,
    /// The learned network, each test row's continuous streams as their hard state.
    pub network: Confusion,
    /// The same network, continuous streams as virtual evidence: the state weights of q(x*).
    #[serde(default)]
    pub network_soft: Option<Confusion>,
    /// The generator's true structure over the same states (CPTs fitted as the network's).
    #[serde(default)]
    pub true_structure: Option<Confusion>,
    /// The learned network on its own training rows (their hard states): near the test rows'
    /// figure, what limits Table I is the states and the families the network affords, not
    /// overfitting; far above it, the network overfits.
    #[serde(default)]
    pub training_rows: Option<Confusion>,
    pub baseline: Confusion,
    pub baseline_name: String,
    /// The labeller's ceiling per class, when the data knows it.
    #[serde(default)]
    pub ceiling: Option<Vec<f64>>,
    /// Networks over the same states learned with other scores (see `variants`).
    #[serde(default)]
    pub variants: Vec<Variant>,
}

/// A network over the model's training states learned with another score, judged on the
/// same test rows (hard evidence).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// What chose it, e.g. "BDeu, ess by marginal likelihood".
    pub name: String,
    pub score: String,
    /// The target's parents and children.
    pub target_neighbours: Vec<String>,
    pub edges: usize,
    pub shd: Option<usize>,
    pub confusion: Confusion,
    /// Mean ln p(row) of the test rows, every stream at its hard state.
    #[serde(default)]
    pub test_log_likelihood: Option<f64>,
}

/// Fig. 2 for one object: p(task | O) and, per task, the likelihood of grasp directions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectAffordance {
    pub object: String,
    pub class: String,
    /// Sphere centre: the mean grasp position of the object's rows, in the position stream's
    /// units (the directions of the map are taken from it).
    pub centre: Vec<f64>,
    /// p(task | the object's O streams), per task.
    pub mass: Vec<f64>,
    /// Per task, per sphere direction: p(task | O) × the smoothed density of the decoded
    /// grasp positions' directions; summed over tasks and directions it is 1.
    pub heat: Vec<Vec<f64>>,
    /// Per pair of tasks, the total-variation distance between their direction densities
    /// (each normalised to 1): how much the maps differ in shape, whatever their mass.
    #[serde(default)]
    pub shape_tv: Vec<Vec<f64>>,
    /// Per task, the mean z of the directions under its density (tools stand on their
    /// handle: negative is towards the handle, positive towards the working part).
    #[serde(default)]
    pub mean_direction_z: Vec<f64>,
}

impl ObjectAffordance {
    /// The largest heat over the object's tasks and directions: dividing by it normalises the
    /// object's maps across tasks to [0, 1] (positive even for an all-zero map).
    pub fn heat_peak(&self) -> f64 {
        self.heat
            .iter()
            .flatten()
            .copied()
            .fold(0.0, f64::max)
            .max(1e-300)
    }
}

/// Fig. 2 data for every object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Affordance {
    pub position: String,
    pub tasks: Vec<String>,
    /// Unit directions (Fibonacci lattice), shared by every object.
    pub directions: Vec<[f64; 3]>,
    pub objects: Vec<ObjectAffordance>,
    /// Per object class, per task: mean of p(task | O) over the class's objects.
    pub by_class: BTreeMap<String, BTreeMap<String, f64>>,
}

/// Fig. 1's numbers for one stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamSummary {
    pub name: String,
    pub group: String,
    pub with_prior: SeparationStats,
    pub without_prior: Option<SeparationStats>,
    pub auto_m: Option<super::model::AutoMCurve>,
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
    pub states_curve: Option<super::model::StatesCurve>,
    /// How the question then set it, for an evidence stream (`states.refine`).
    #[serde(default)]
    pub target_curve: Option<super::model::TargetCurve>,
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
    /// (`evaluate.discretisers`; [`super::discretisers`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub discretisers: Vec<DiscretiserResult>,
    /// The streams with missing cells, over every row of the data.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<MissingCells>,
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

/// Evaluates a trained model on its dataset.
pub fn evaluate(model: &PipelineModel, data: &Dataset) -> Result<Evaluation, QueryError> {
    let train = discretise(data, &data.train_rows(), &model.models, EvidenceMode::Hard);
    let test = &data.manifest.split.test;
    let all: Vec<usize> = (0..model.streams.len()).collect();
    let test_rows = (!test.is_empty())
        .then(|| row_states(model, data, test, &all))
        .transpose()?;
    let test_states = test_rows.as_deref().map(|st| discrete_states(model, st));
    let truth = true_network(model, data, &train);
    let missing = missing_cells(data);
    // The naive rules (bins, k-means) need complete rows: with missing cells they are not run.
    let discretisers = match &test_rows {
        Some(test) if model.config.evaluate.discretisers && missing.is_empty() => {
            let inputs = Inputs {
                train: &train,
                test,
                truth: truth.as_ref().map(|t| t.parents.as_slice()),
            };
            compare(model, data, &inputs)?
        }
        _ => Vec::new(),
    };
    let test_rows = test_rows.as_deref().zip(test_states.as_ref());
    Ok(Evaluation {
        classification: classify(model, data, &train, test_rows, truth.as_ref())?,
        affordance: affordance(model, data)?,
        streams: streams(model, &train),
        structure: structure(model, data, test_states.as_ref(), truth.as_ref()),
        recovery: recovery(model, data, &train)?,
        discretisers,
        missing,
    })
}

/// The given rows' evidence on the given streams, both ways from one mapping of each
/// continuous stream through its GP-LVM's q(x*): discrete streams as their state everywhere;
/// continuous ones as their hard state in `hard` and as virtual evidence (the state weights)
/// in `soft`.
pub struct RowEvidence {
    pub hard: Vec<Vec<(usize, Evidence)>>,
    pub soft: Vec<Vec<(usize, Evidence)>>,
}

pub fn row_evidence(
    model: &PipelineModel,
    data: &Dataset,
    rows: &[usize],
    streams: &[usize],
) -> Result<RowEvidence, QueryError> {
    Ok(evidence_of(
        &row_states(model, data, rows, streams)?,
        rows.len(),
    ))
}

/// One stream's states on some rows: its index, each row's hard state, and for a continuous
/// stream the state weights (rows × states).
pub(super) struct StreamStates {
    pub stream: usize,
    pub hard: Vec<usize>,
    /// Per row, whether the stream is observed there (a missing stream gives no evidence).
    pub observed: Vec<bool>,
    pub weights: Option<Mat<f64>>,
    /// A continuous stream's q(x*) = N(mean, diag var) (rows × Q each).
    pub latent: Option<(Mat<f64>, Mat<f64>)>,
}

/// The states of `rows` on each of `streams`, each continuous stream mapped through its
/// GP-LVM's q(x*) once.
fn row_states(
    model: &PipelineModel,
    data: &Dataset,
    rows: &[usize],
    streams: &[usize],
) -> Result<Vec<StreamStates>, QueryError> {
    streams
        .iter()
        .map(|&s| {
            Ok(match &data.values[s] {
                StreamValues::Discrete(v) => StreamStates {
                    stream: s,
                    hard: rows
                        .iter()
                        .map(|&r| (v[r] != MISSING) as usize * v[r] as usize)
                        .collect(),
                    observed: rows.iter().map(|&r| v[r] != MISSING).collect(),
                    weights: None,
                    latent: None,
                },
                StreamValues::Continuous(_) => {
                    let (mean, var) = model.place(s, rows_of(data, s, rows).as_ref())?;
                    let a = model
                        .continuous(s)?
                        .assign_latent(mean.as_ref(), var.as_ref());
                    StreamStates {
                        stream: s,
                        hard: a.hard,
                        observed: rows.iter().map(|&r| data.observed(s, r)).collect(),
                        weights: Some(a.soft),
                        latent: Some((mean, var)),
                    }
                }
            })
        })
        .collect()
}

/// The evidence of `n` rows on the streams of `states` (see [`RowEvidence`]).
fn evidence_of<'a>(states: impl IntoIterator<Item = &'a StreamStates>, n: usize) -> RowEvidence {
    let mut hard: Vec<Vec<(usize, Evidence)>> = vec![Vec::new(); n];
    let mut soft = hard.clone();
    for st in states {
        for (i, (h, w)) in hard.iter_mut().zip(&mut soft).enumerate() {
            if !st.observed[i] {
                continue;
            }
            h.push((st.stream, Evidence::Hard(st.hard[i])));
            w.push((
                st.stream,
                match &st.weights {
                    Some(m) => Evidence::Virtual(m.row(i).iter().copied().collect()),
                    None => Evidence::Hard(st.hard[i]),
                },
            ));
        }
    }
    RowEvidence { hard, soft }
}

/// The posteriors of `target` given each row's evidence, in the network of `engine`.
pub(super) fn posteriors(
    engine: &Engine,
    evidence: &[Vec<(usize, Evidence)>],
    target: usize,
) -> Result<Vec<Vec<f64>>, QueryError> {
    evidence
        .par_iter()
        .map(|e| Ok(engine.posterior(e, target)?))
        .collect()
}

fn classify(
    model: &PipelineModel,
    data: &Dataset,
    train: &DiscreteData,
    test_rows: Option<(&[StreamStates], &DiscreteData)>,
    truth_net: Option<&Network>,
) -> Result<Option<Classification>, QueryError> {
    let opts = &model.config.evaluate;
    let specs = &data.manifest.streams;
    let test = &data.manifest.split.test;
    let (Some((target, evidence)), Some((test_rows, test_states))) =
        (opts.question(specs), test_rows)
    else {
        return Ok(None);
    };
    let StreamValues::Discrete(labels) = &data.values[target] else {
        unreachable!()
    };
    // The rows whose target is missing cannot be judged.
    let judged: Vec<usize> = (0..test.len())
        .filter(|&i| labels[test[i]] != MISSING)
        .collect();
    let truth: Vec<usize> = judged.iter().map(|&i| labels[test[i]] as usize).collect();
    let classes = specs[target].states.clone();
    let RowEvidence { hard, soft } = evidence_of(
        test_rows.iter().filter(|st| evidence.contains(&st.stream)),
        test.len(),
    );
    let pick = |e: Vec<Vec<(usize, Evidence)>>| -> Vec<Vec<(usize, Evidence)>> {
        judged.iter().map(|&i| e[i].clone()).collect()
    };
    let (hard, soft) = (pick(hard), pick(soft));
    let judge = |engine: &Engine, e: &[Vec<(usize, Evidence)>]| -> Result<Confusion, QueryError> {
        let p = posteriors(engine, e, target)?;
        Ok(Confusion::of_posteriors(&truth, &p, classes.len()))
    };
    let network = judge(model.engine(), &hard)?;
    let network_soft = judge(model.engine(), &soft)?;
    let true_structure = truth_net
        .map(|net| judge(&Engine::new(net), &hard))
        .transpose()?;
    let training_rows = {
        let judged = train.observed_rows(target, 0..train.n_rows());
        let in_sample: Vec<Vec<(usize, Evidence)>> = judged
            .iter()
            .map(|&r| train.hard_evidence(r, &evidence))
            .collect();
        let labels: Vec<usize> = judged
            .iter()
            .map(|&r| train.columns[target][r] as usize)
            .collect();
        let p = posteriors(model.engine(), &in_sample, target)?;
        Confusion::of_posteriors(&labels, &p, classes.len())
    };
    let variants = variants(model, train)?
        .into_iter()
        .map(|(name, score, net)| {
            let names = |vs: Vec<usize>| -> Vec<String> {
                vs.into_iter().map(|v| specs[v].name.clone()).collect()
            };
            let mut neighbours = net.parents[target].clone();
            neighbours.extend((0..specs.len()).filter(|&v| net.parents[v].contains(&target)));
            Ok(Variant {
                name,
                score,
                target_neighbours: names(neighbours),
                edges: net.parents.iter().map(Vec::len).sum(),
                shd: truth_net.map(|t| shd(&net.parents, &t.parents)),
                confusion: judge(&Engine::new(&net), &hard)?,
                test_log_likelihood: Some(mean_log_likelihood(&net, test_states)),
            })
        })
        .collect::<Result<_, QueryError>>()?;
    let baseline: Vec<usize> = {
        let all = nearest_neighbours(data, &evidence, target, opts.neighbours);
        judged.iter().map(|&i| all[i]).collect()
    };
    let ceiling = data
        .manifest
        .ceiling
        .as_ref()
        .filter(|c| opts.target.as_deref() == Some(c.target.as_str()))
        .map(|c| c.accuracy_per_state.clone());
    Ok(Some(Classification {
        target: specs[target].name.clone(),
        evidence: evidence.iter().map(|&s| specs[s].name.clone()).collect(),
        test_rows: judged.len(),
        network,
        network_soft: Some(network_soft),
        true_structure,
        training_rows: Some(training_rows),
        baseline: Confusion::of(&truth, &baseline, classes.len()),
        baseline_name: format!(
            "{}-nearest-neighbour vote on the raw evidence streams (continuous columns standardised on the training split, discrete streams one-hot)",
            opts.neighbours
        ),
        classes,
        ceiling,
        variants,
    }))
}

/// Networks over the training states `train` by three rules, each with its CPTs fitted as the
/// model's — BIC; BDeu with the ess of largest marginal likelihood (the BDeu score of its best
/// structure) over [`ESS_GRID`](super::train::ESS_GRID); BIC with tree CPTs — and the model's
/// own network last (`score = "auto"`: the score by held-out log-likelihood, tables or trees
/// by the target's).
fn variants(
    model: &PipelineModel,
    train: &DiscreteData,
) -> Result<Vec<(String, String, Network)>, QueryError> {
    let config = &model.config;
    let estimator = Estimator::Bdeu(config.bn.parameter_ess);
    let search = |e: super::train::TrainError| QueryError::Search(e.to_string());
    let scores = score_candidates();
    let full: Vec<(Vec<Vec<usize>>, f64)> = scores
        .par_iter()
        .map(|&sc| learn_structure(config, train, sc))
        .collect::<Result<_, _>>()
        .map_err(search)?;
    let marginal = |i: usize| match scores[i] {
        Score::Bdeu(_) => full[i].1,
        _ => f64::NEG_INFINITY,
    };
    let ml = argmax(&(0..scores.len()).map(marginal).collect::<Vec<_>>());
    let tree = scores
        .iter()
        .position(|&s| s == Score::BicTree)
        .expect("a candidate");
    let net = |i: usize| {
        fit_parameters_with(train, &full[i].0, estimator, Rows::of(scores[i]), "variant")
    };
    Ok(vec![
        ("BIC".into(), scores[0].to_string(), net(0)),
        (
            "BDeu, ess by marginal likelihood".into(),
            scores[ml].to_string(),
            net(ml),
        ),
        ("BIC, tree CPTs".into(), scores[tree].to_string(), net(tree)),
        (
            if config.bn.score == ScoreName::Auto {
                "the model's (score by held-out log-likelihood)"
            } else {
                "the model's (score as configured)"
            }
            .into(),
            model.score.clone(),
            model.network.clone(),
        ),
    ])
}

/// The generator's true structure over the model's streams, when the data has one, with its
/// CPTs fitted on the training states as the model's are (Table I's truth row and the
/// structure's held-out check).
fn true_network(model: &PipelineModel, data: &Dataset, train: &DiscreteData) -> Option<Network> {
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

/// The baseline: k-NN on the raw features of the evidence streams.
fn nearest_neighbours(data: &Dataset, evidence: &[usize], target: usize, k: usize) -> Vec<usize> {
    let train = data.train_rows();
    let test = &data.manifest.split.test;
    let features = |rows: &[usize]| -> Vec<Vec<f64>> {
        let mut out = vec![Vec::new(); rows.len()];
        for &s in evidence {
            match &data.values[s] {
                StreamValues::Continuous(_) => {
                    let all = rows_of(data, s, &train);
                    let x = rows_of(data, s, rows);
                    for j in 0..x.ncols() {
                        let seen = || all.col(j).iter().copied().filter(|v| !v.is_nan());
                        let n = seen().count().max(1) as f64;
                        let mean = seen().sum::<f64>() / n;
                        let sd = (seen().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
                        let sd = if sd > 0.0 { sd } else { 1.0 };
                        for (i, f) in out.iter_mut().enumerate() {
                            f.push((x[(i, j)] - mean) / sd);
                        }
                    }
                }
                StreamValues::Discrete(v) => {
                    let card = data.manifest.streams[s].states.len();
                    for (f, &r) in out.iter_mut().zip(rows) {
                        f.extend((0..card).map(|c| match v[r] {
                            MISSING => f64::NAN,
                            k if k as usize == c => 1.0,
                            _ => 0.0,
                        }));
                    }
                }
            }
        }
        out
    };
    let StreamValues::Discrete(labels) = &data.values[target] else {
        unreachable!()
    };
    // Neighbours are training rows with a label; a missing feature (NaN) drops out of a
    // distance, which is the mean over the features both rows have.
    let labelled: Vec<usize> = train
        .iter()
        .copied()
        .filter(|&r| labels[r] != MISSING)
        .collect();
    let (ftrain, ftest) = (features(&labelled), features(test));
    let classes = data.manifest.streams[target].states.len();
    ftest
        .par_iter()
        .map(|x| {
            let mut d: Vec<(f64, usize)> = ftrain
                .iter()
                .zip(&labelled)
                .map(|(f, &r)| (mean_square_gap(f, x), labels[r] as usize))
                .collect();
            let k = k.min(d.len());
            d.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
            d[..k].sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut votes = vec![0usize; classes];
            d[..k].iter().for_each(|&(_, c)| votes[c] += 1);
            let top = *votes.iter().max().expect("a class");
            // Ties go to the nearest neighbour among the tied classes.
            d[..k]
                .iter()
                .find(|&&(_, c)| votes[c] == top)
                .expect("a neighbour")
                .1
        })
        .collect()
}

/// The mean of (a − b)² over the entries both have (not NaN), ∞ when they share none; the
/// sum of squares when nothing is missing, up to the constant factor.
fn mean_square_gap(a: &[f64], b: &[f64]) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for (x, y) in a.iter().zip(b) {
        let d = x - y;
        if !d.is_nan() {
            sum += d * d;
            count += 1;
        }
    }
    if count == 0 {
        f64::INFINITY
    } else if count == a.len() {
        sum
    } else {
        sum * a.len() as f64 / count as f64
    }
}

/// `n` nearly uniform unit directions (a Fibonacci lattice).
pub fn sphere_directions(n: usize) -> Vec<[f64; 3]> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            [r * a.cos(), r * a.sin(), z]
        })
        .collect()
}

fn affordance(model: &PipelineModel, data: &Dataset) -> Result<Option<Affordance>, QueryError> {
    let opts = &model.config.evaluate;
    let m = &data.manifest;
    let (Some(target), Ok(position), Some(row_objects)) = (
        model.target(),
        model.stream(&opts.position),
        &data.row_objects,
    ) else {
        return Ok(None);
    };
    if !model.is_continuous(position)
        || model.is_continuous(target)
        || m.streams[position].columns.len() != 3
    {
        return Ok(None);
    }
    let object_streams: Vec<usize> = (0..m.streams.len())
        .filter(|&s| m.streams[s].group == "O")
        .collect();
    // One representative row per object (its O streams are the object's, whatever the row).
    let mut first = vec![None; m.objects.len()];
    for (r, &o) in row_objects.iter().enumerate() {
        first[o].get_or_insert(r);
    }
    let present: Vec<usize> = (0..m.objects.len())
        .filter(|&o| first[o].is_some())
        .collect();
    let reps: Vec<usize> = present
        .iter()
        .map(|&o| first[o].expect("present"))
        .collect();
    let evidence = row_evidence(model, data, &reps, &object_streams)?.hard;
    let positions = rows_of(data, position, &(0..data.rows).collect::<Vec<_>>());
    let directions = sphere_directions(opts.sphere_points);
    let tasks = m.streams[target].states.clone();
    let objects: Vec<ObjectAffordance> = present
        .par_iter()
        .zip(&evidence)
        .map(|(&o, e)| {
            let mine: Vec<usize> = (0..data.rows).filter(|&r| row_objects[r] == o).collect();
            let centre: Vec<f64> = (0..3)
                .map(|j| mine.iter().map(|&r| positions[(r, j)]).sum::<f64>() / mine.len() as f64)
                .collect();
            let mass = model.posterior(e, target)?;
            let mut heat = Vec::with_capacity(tasks.len());
            let mut shapes = Vec::with_capacity(tasks.len());
            for (k, &pk) in mass.iter().enumerate() {
                let mut ek = e.clone();
                ek.push((target, Evidence::Hard(k)));
                let mu = model.posterior(&ek, position)?;
                let mut rng =
                    StdRng::seed_from_u64(model.config.seed ^ ((o as u64) << 8) ^ k as u64);
                let decoded = model.decode(position, &mu, opts.samples, &mut rng)?;
                let shape = direction_density(&decoded.mean, &centre, &directions);
                heat.push(shape.iter().map(|h| h * pk).collect());
                shapes.push(shape);
            }
            let shape_tv = shapes
                .iter()
                .map(|a| {
                    shapes
                        .iter()
                        .map(|b| 0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>())
                        .collect()
                })
                .collect();
            let mean_direction_z = shapes
                .iter()
                .map(|h| h.iter().zip(&directions).map(|(w, d)| w * d[2]).sum())
                .collect();
            Ok(ObjectAffordance {
                object: m.objects[o].name.clone(),
                class: m.objects[o].class.clone(),
                centre,
                mass,
                heat,
                shape_tv,
                mean_direction_z,
            })
        })
        .collect::<Result<_, QueryError>>()?;
    let mut by_class: BTreeMap<String, (Vec<f64>, usize)> = BTreeMap::new();
    for a in &objects {
        let entry = by_class
            .entry(a.class.clone())
            .or_insert((vec![0.0; tasks.len()], 0));
        entry.0.iter_mut().zip(&a.mass).for_each(|(s, p)| *s += p);
        entry.1 += 1;
    }
    let by_class = by_class
        .into_iter()
        .map(|(c, (sum, n))| {
            (
                c,
                tasks
                    .iter()
                    .cloned()
                    .zip(sum.into_iter().map(|s| s / n as f64))
                    .collect(),
            )
        })
        .collect();
    Ok(Some(Affordance {
        position: opts.position.clone(),
        tasks,
        directions,
        objects,
        by_class,
    }))
}

/// Smoothed density of the directions of `points` (rows) seen from `centre`, on the lattice
/// `directions`, normalised to sum to 1.
fn direction_density(points: &Mat<f64>, centre: &[f64], directions: &[[f64; 3]]) -> Vec<f64> {
    let units: Vec<[f64; 3]> = (0..points.nrows())
        .filter_map(|i| {
            let v = [0, 1, 2].map(|j| points[(i, j)] - centre[j]);
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            (n > 0.0).then(|| v.map(|x| x / n))
        })
        .collect();
    let mut h: Vec<f64> = directions
        .iter()
        .map(|d| {
            units
                .iter()
                .map(|u| (KAPPA * (d[0] * u[0] + d[1] * u[1] + d[2] * u[2] - 1.0)).exp())
                .sum()
        })
        .collect();
    let total: f64 = h.iter().sum();
    if total > 0.0 {
        h.iter_mut().for_each(|x| *x /= total);
    }
    h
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
                states: m.k(),
                state_rule: if m.states.is_some() {
                    "merged"
                } else {
                    "inducing"
                }
                .into(),
                states_mean_max_weight: m.assign_training().mean_max_weight(),
                states_curve: m.states.as_ref().and_then(|st| st.curve.clone()),
                target_curve: m.states.as_ref().and_then(|st| st.target_curve.clone()),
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

fn structure(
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
fn mean_log_likelihood(net: &Network, states: &DiscreteData) -> f64 {
    let rows = states.complete_rows(0..states.n_rows());
    log_likelihood(net, states, &rows) / rows.len().max(1) as f64
}

/// The hard states of every stream (`states` in stream order) as discrete data over the
/// network's variables.
fn discrete_states(model: &PipelineModel, states: &[StreamStates]) -> DiscreteData {
    let mut out = DiscreteData {
        vars: model.network.vars.clone(),
        columns: states
            .iter()
            .map(|st| st.hard.iter().map(|&k| k as u32).collect())
            .collect(),
        weights: None,
        soft: vec![None; states.len()],
    };
    for st in states {
        out.mark_unobserved(st.stream, &st.observed);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lattice_is_unit_and_balanced_and_the_density_peaks_where_the_points_are() {
        let d = sphere_directions(500);
        for v in &d {
            assert!(((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - 1.0).abs() < 1e-12);
        }
        let mean: Vec<f64> = (0..3)
            .map(|j| d.iter().map(|v| v[j]).sum::<f64>() / 500.0)
            .collect();
        assert!(mean.iter().all(|m| m.abs() < 0.01), "{mean:?}");
        // Points straight above the centre: the density peaks at the top direction.
        let pts = Mat::from_fn(10, 3, |i, j| if j == 2 { 1.0 + i as f64 } else { 0.0 });
        let h = direction_density(&pts, &[0.0, 0.0, 0.0], &d);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let top = argmax(&h);
        assert!(d[top][2] > 0.99, "{:?}", d[top]);
    }

    #[test]
    fn confusion_counts_rows_as_truth() {
        let c = Confusion::of(&[0, 0, 1, 1, 1], &[0, 1, 1, 1, 0], 2);
        assert_eq!(c.counts, vec![vec![1, 1], vec![1, 2]]);
        assert_eq!(c.accuracy_per_class, vec![0.5, 2.0 / 3.0]);
        assert!((c.accuracy - 0.6).abs() < 1e-12);
    }
}
