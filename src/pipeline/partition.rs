//! A run's rows past one machine (docs/scale.md, *Past one machine*): what a partition of rows
//! placed through a model trained on a sample sends to the reduce, and the model learned again
//! from the sum. Two reductions:
//! - [`relearn_network`]: the states at the model's numbers of states, as distinct rows with
//!   counts — the network learned again, every stream's K kept;
//! - [`restate_network`]: each row's state at *every* candidate K of each merged stream, with
//!   the additive parts of each level's emission term ([`partition_levels`]) — K chosen again
//!   over all rows by the joint criterion J of [`super::state_count`], as `latentbn run` chooses
//!   it over all its rows, then the network. A sample of 4 000 rows pins a GP-LVM's few dozen
//!   global numbers, but not K: BIC's penalty grows with ln N, and at 10⁶ rows J keeps states a
//!   4 000-row sample cannot pay for (BENCHMARKS.md, *Placement on Dask*).
//!
//! And the evaluation's share of a partition ([`question_counts`]): Table I's question asked
//! of its rows, as confusion counts and a sum of log-likelihoods that add over partitions.

use super::config::Emission;
use super::config::EvidenceMode::Hard;
use super::discrete::{discretise, of_assignments, rows_of};
use super::error::TrainError;
use super::evaluate::row_evidence;
use super::evaluate::rows::posteriors;
use super::model::{LearnedNetwork, PipelineModel, StreamModel};
use super::selection::argmax;
use super::selection::{final_structure, learn_structure_shared};
use super::state_count::{Level, StreamLevels, choose, counts_emission, with_levels};
use super::train::fit_network;
use crate::bn::score::Score;
use crate::bn::search::Shared;
use crate::bn::{DiscreteData, Variable};
use crate::dataset::{Dataset, MISSING, StreamValues};
use crate::gplvm::Assignment;
use faer::Mat;

/// The candidate numbers of states of each of the model's streams whose K the reduce chooses
/// (a merged stream's: `states.candidates` within its M and the K its choice starts from, as
/// training chooses them); empty for a stream that keeps its states (a discrete stream, a
/// fixed K, a naive rule's or the paper's states). Ordered by K.
pub fn level_ks(model: &PipelineModel) -> Vec<Vec<usize>> {
    let config = &model.config;
    (model.models.iter().zip(&model.streams))
        .map(|(m, spec)| {
            let Some(m) = m
                .as_ref()
                .filter(|m| m.states.is_some() && m.naive.is_none())
            else {
                return vec![];
            };
            let mm = m.gplvm.params.m();
            if config.k_fixed(&spec.name, spec.columns.len(), mm).is_some() {
                return vec![];
            }
            let mut ks = config.states.candidates_within(mm);
            ks.push(start_k(model, m));
            ks.sort_unstable();
            ks.dedup();
            ks
        })
        .collect()
}

/// Where training's choice of K starts for stream model `m`: `states.count` within its M.
fn start_k(model: &PipelineModel, m: &StreamModel) -> usize {
    model.config.states.count.clamp(1, m.gplvm.params.m())
}

/// One partition's rows placed through a model, at every candidate level: `states` is rows ×
/// columns (row-major), the columns each stream's state at the model's K (a stream that keeps
/// its states) or one per candidate K of [`level_ks`]; −1 where the row misses the stream.
/// States are 16-bit: at 10⁷ rows of 74 columns the table the reduce holds is 1.5 GB.
/// `sums` holds, per candidate level in the same order, the additive parts of its emission
/// term over the rows (those missing the stream too, as training counts them): Σ ln w(s_n)
/// of each row's state weight, Σ w(s_n), then the rows in each of the K states.
#[derive(Clone, Debug, PartialEq)]
pub struct PartitionLevels {
    pub rows: usize,
    pub columns: usize,
    pub states: Vec<i16>,
    pub sums: Vec<f64>,
}

/// The length of [`PartitionLevels::sums`] for candidate levels `ks`.
pub fn sums_len(ks: &[Vec<usize>]) -> usize {
    ks.iter().flatten().map(|k| 2 + k).sum()
}

/// The number of state columns for candidate levels `ks`.
pub fn columns_len(ks: &[Vec<usize>]) -> usize {
    ks.iter().map(|k| k.len().max(1)).sum()
}

/// [`PartitionLevels`] of `rows` of `data` placed through `model` (each continuous stream's
/// rows with its GP-LVM fixed, as `latentbn states` places them). The states' emission
/// `gaussian` needs the states' Gaussians over every row's latent mean and is refused. Errors
/// are one line naming the stream or setting.
pub fn partition_levels(
    model: &PipelineModel,
    data: &Dataset,
    rows: &[usize],
) -> Result<PartitionLevels, String> {
    model.check_data(data)?;
    let ks = level_ks(model);
    if let Some(v) = (model.network.vars.iter()).find(|v| v.card() > i16::MAX as usize) {
        return Err(format!(
            "stream '{}' has {} states, more than a level table holds ({})",
            v.name,
            v.card(),
            i16::MAX
        ));
    }
    if model.config.states.emission == Emission::Gaussian && ks.iter().any(|k| !k.is_empty()) {
        return Err(
            "states.emission = \"gaussian\": its states' Gaussians are fitted over \
                    every row, not summed over partitions"
                .into(),
        );
    }
    let placed = (0..data.values.len())
        .map(|s| match &model.models[s] {
            Some(m) => {
                let raw = rows_of(data, s, rows);
                let (mean, var) = model.place(s, raw.as_ref())?;
                let a = m.assign_rows(raw.as_ref(), (mean.as_ref(), var.as_ref()));
                Ok(Some((a, mean, var)))
            }
            None => Ok(None),
        })
        .collect::<Result<Vec<_>, super::model::QueryError>>()
        .map_err(|e| e.to_string())?;
    let (assignments, latent): (Vec<_>, Vec<_>) = (placed.into_iter())
        .map(|p| match p {
            Some((a, mean, var)) => (Some(a), Some((mean, var))),
            None => (None, None),
        })
        .unzip();
    let at_model = of_assignments(data, rows, &model.models, assignments, Hard);
    Ok(levels_of(model, &at_model, &latent))
}

/// [`PartitionLevels`] of the model's own training rows of `data` at their fitted q(x): what
/// the one-machine run chose its numbers of states from ([`restate_network`] of them, each row
/// counted once, is the run's choice when it had no question to refine it by).
pub fn training_levels(model: &PipelineModel, data: &Dataset) -> PartitionLevels {
    let at_model = discretise(data, &data.train_rows(), &model.models, Hard);
    let latent: Vec<_> = (model.models.iter())
        .map(|m| {
            let p = &m.as_ref()?.gplvm.params;
            Some((p.x_mean.clone(), p.x_var.clone()))
        })
        .collect();
    levels_of(model, &at_model, &latent)
}

/// [`PartitionLevels`] of rows whose states at the model's K are `at_model` (their unobserved
/// cells marked) and whose continuous streams' q(x) are `latent` (means, variances).
fn levels_of(
    model: &PipelineModel,
    at_model: &DiscreteData,
    latent: &[Option<(Mat<f64>, Mat<f64>)>],
) -> PartitionLevels {
    let ks = level_ks(model);
    let n = at_model.n_rows();
    let mut columns: Vec<Vec<i16>> = Vec::new();
    let mut sums = Vec::with_capacity(sums_len(&ks));
    for (s, ks) in ks.iter().enumerate() {
        let observed = |r: usize| !at_model.unobserved(s, r);
        if ks.is_empty() {
            let c = &at_model.columns[s];
            columns.push(
                (0..n)
                    .map(|r| state_or_missing(observed(r), c[r]))
                    .collect(),
            );
            continue;
        }
        let m = model.models[s]
            .as_ref()
            .expect("a merged stream has a model");
        let (mean, var) = latent[s].as_ref().expect("a continuous stream is placed");
        let resp = m.mixture.responsibilities(mean.as_ref(), var.as_ref());
        let hierarchy = &m.states.as_ref().expect("a merged stream").hierarchy;
        for &k in ks {
            let a = Assignment::from_weights(hierarchy.level(k).weights(resp.as_ref()));
            let weight = |r: usize| a.soft[(r, a.hard[r])];
            sums.push((0..n).map(|r| weight(r).max(f64::MIN_POSITIVE).ln()).sum());
            sums.push((0..n).map(weight).sum());
            let mut count = vec![0.0; k];
            a.hard.iter().for_each(|&h| count[h] += 1.0);
            sums.extend(count);
            let hard = &a.hard;
            columns.push(
                (0..n)
                    .map(|r| state_or_missing(observed(r), hard[r] as u32))
                    .collect(),
            );
        }
    }
    let width = columns.len();
    let states = (0..n * width)
        .map(|t| columns[t % width][t / width])
        .collect();
    PartitionLevels {
        rows: n,
        columns: width,
        states,
        sums,
    }
}

/// A level table's cell: the state, or −1 where the row misses the stream (states beyond
/// `i16::MAX` are refused before).
fn state_or_missing(observed: bool, state: u32) -> i16 {
    if observed { state as i16 } else { -1 }
}

/// The partitions' levels summed: distinct rows of states (rows × [`columns_len`], −1
/// missing) with their `counts`, and the partitions' `sums` added.
#[derive(Clone, Debug)]
pub struct LevelTable {
    pub states: Vec<i16>,
    pub counts: Vec<f64>,
    pub sums: Vec<f64>,
}

/// `model` with each merged stream's number of states chosen again over the rows `table`
/// sums (by J, the structure searched with the model's pipeline's states score, starting from
/// `states.count` as training starts), then its network learned from those rows at the chosen
/// levels by the model's search and score. The streams' GP-LVMs and latent mixtures stay the
/// model's; the question's refinement of the evidence streams' K (a validation fold of rows)
/// is not done.
pub fn restate_network(
    model: &PipelineModel,
    table: &LevelTable,
) -> Result<PipelineModel, TrainError> {
    let ks = level_ks(model);
    let net = &model.network;
    let width = columns_len(&ks);
    let bad = |what: String| TrainError::Parameters(what);
    if table.sums.len() != sums_len(&ks) {
        return Err(bad(format!(
            "sums: {} values for the model's {} (were the levels placed through this model?)",
            table.sums.len(),
            sums_len(&ks)
        )));
    }
    if table.states.len() != table.counts.len() * width {
        return Err(bad(format!(
            "states: {} values for {} rows of {width} columns",
            table.states.len(),
            table.counts.len()
        )));
    }
    if let Some(c) = table.counts.iter().find(|c| !(c.is_finite() && **c >= 0.0)) {
        return Err(bad(format!("counts: {c} is not a count")));
    }
    let n_rows = table.counts.len();
    let n: f64 = table.counts.iter().sum();
    // Each column's states and where it is observed; the columns' cardinalities.
    let mut cards = Vec::with_capacity(width);
    for (v, ks) in ks.iter().enumerate() {
        match ks.as_slice() {
            [] => cards.push(net.vars[v].card()),
            ks => cards.extend(ks),
        }
    }
    let column = |c: usize| -> Result<(Vec<u32>, Vec<bool>), TrainError> {
        let mut states = Vec::with_capacity(n_rows);
        let mut seen = Vec::with_capacity(n_rows);
        for r in 0..n_rows {
            match table.states[r * width + c] {
                -1 => {
                    states.push(0);
                    seen.push(false);
                }
                x if (0..cards[c] as i64).contains(&i64::from(x)) => {
                    states.push(x as u32);
                    seen.push(true);
                }
                x => {
                    return Err(bad(format!(
                        "states: row {r}, column {c}: {x} is not one of its {} states (or -1)",
                        cards[c]
                    )));
                }
            }
        }
        Ok((states, seen))
    };
    let config = &model.config;
    let mut base = DiscreteData {
        vars: net.vars.clone(),
        columns: Vec::with_capacity(ks.len()),
        weights: Some(table.counts.clone()),
        soft: vec![None; ks.len()],
    };
    let mut observed = Vec::with_capacity(ks.len());
    let mut streams = Vec::new();
    let (mut c, mut at_sum) = (0, 0);
    for (v, ks) in ks.iter().enumerate() {
        if ks.is_empty() {
            let (states, seen) = column(c)?;
            base.columns.push(states);
            observed.push(seen);
            c += 1;
            continue;
        }
        let m = model.models[v]
            .as_ref()
            .expect("a merged stream has a model");
        let (q, mm) = (m.gplvm.params.q(), m.mixture.len());
        let mut levels = Vec::with_capacity(ks.len());
        let mut seen = Vec::new();
        for &k in ks {
            let (hard, s) = column(c)?;
            let s_ = &table.sums[at_sum..at_sum + 2 + k];
            let rows_term = counts_emission(&s_[2..]);
            let emission = match (config.states.emission, q) {
                (Emission::Rows, _) | (Emission::Auto, 1) => rows_term,
                _ => s_[0] + rows_term - 0.5 * n.ln() * (mm - k) as f64,
            };
            levels.push(Level {
                k,
                hard,
                emission,
                mean_max_weight: s_[1] / n,
            });
            (seen, c, at_sum) = (s, c + 1, at_sum + 2 + k);
        }
        let start = start_k(model, m);
        let level = StreamLevels::starting_near(v, levels, start);
        base.columns.push(level.levels[level.start].hard.clone());
        base.vars[v] = Variable {
            name: net.vars[v].name.clone(),
            states: super::state_count::merged_state_names(start),
        };
        observed.push(seen);
        streams.push(level);
    }
    for (v, seen) in observed.iter().enumerate() {
        base.mark_unobserved(v, seen);
    }
    let states_score = model.pipeline.states_score(config);
    let search = |d: &DiscreteData, shared: Shared<'_>| {
        learn_structure_shared(config, d, states_score, Some(shared))
            .map(|(_, score, fresh)| (score, fresh))
    };
    let chosen = choose(&base, &streams, config.states.sweeps, &search, &|| false)?;
    let mut models = model.models.clone();
    let mut at = Vec::with_capacity(streams.len());
    for (st, (i, curve)) in streams.iter().zip(chosen) {
        let merged = (models[st.var].as_mut())
            .and_then(|m| m.states.as_mut())
            .expect("a merged stream");
        merged.k = st.levels[i].k;
        merged.curve = Some(curve);
        merged.target_curve = None;
        at.push(i);
    }
    let data = with_levels(&base, &streams, &at);
    learned_again(
        model,
        models,
        &data,
        "numbers of states chosen and network learned again",
    )
}

/// Table I's question asked of some rows, as sums over them: what a partition sends for the
/// evaluation to be summed over partitions.
#[derive(Clone, Debug, PartialEq)]
pub struct QuestionCounts {
    /// The target's states, the confusion's order.
    pub classes: Vec<String>,
    /// `counts[true][predicted]`, the prediction the posterior's most probable state.
    pub counts: Vec<Vec<u64>>,
    /// Σ ln p(true state | evidence) over the rows judged.
    pub log_likelihood: f64,
}

/// The model's question (its target given its evidence streams, with the evidence Table I
/// uses: [`PipelineModel::soft_question`]) asked of `rows` of `data` whose target is observed,
/// each continuous evidence stream's rows placed with its GP-LVM fixed — what the evaluation's
/// Table I counts over the test rows ([`super::evaluate::Classification::network`]). `None`
/// without a question.
pub fn question_counts(
    model: &PipelineModel,
    data: &Dataset,
    rows: &[usize],
) -> Result<Option<QuestionCounts>, String> {
    model.check_data(data)?;
    let Some((target, evidence)) = model.config.evaluate.question(&model.streams) else {
        return Ok(None);
    };
    let StreamValues::Discrete(labels) = &data.values[target] else {
        return Err(format!(
            "stream '{}' is not discrete",
            model.streams[target].name
        ));
    };
    let judged: Vec<usize> = (rows.iter().copied())
        .filter(|&r| labels[r] != MISSING)
        .collect();
    let asked = row_evidence(model, data, &judged, &evidence).map_err(|e| e.to_string())?;
    let asked = if model.soft_question() {
        asked.soft
    } else {
        asked.hard
    };
    let p = posteriors(model.engine(), &asked, target).map_err(|e| e.to_string())?;
    let classes = model.streams[target].states.clone();
    let mut counts = vec![vec![0; classes.len()]; classes.len()];
    let mut log_likelihood = 0.0;
    for (&r, p) in judged.iter().zip(&p) {
        let t = labels[r] as usize;
        counts[t][argmax(p)] += 1;
        log_likelihood += p[t].max(1e-300).ln();
    }
    Ok(Some(QuestionCounts {
        classes,
        counts,
        log_likelihood,
    }))
}

/// `model` with its network learned again from `data`: states of the model's streams (its
/// network's variables, names and states alike) over any rows — every partition's rows placed
/// through the model, or their distinct configurations with the counts summed over the
/// partitions (`DiscreteData::weights`; docs/scale.md, *Past one machine*) — the structure by
/// the run's own search and score, the CPTs as training fits them. The streams' GP-LVMs, their
/// states and the question's evidence stay the model's.
pub fn relearn_network(
    model: &PipelineModel,
    data: &DiscreteData,
) -> Result<PipelineModel, TrainError> {
    if data.vars != model.network.vars {
        return Err(TrainError::Mismatch);
    }
    learned_again(model, model.models.clone(), data, "learned again")
}

/// The model of `models` (the model's streams, with their states as `data` holds them) whose
/// network is learned from `data` by `model`'s search and score; its description says `what`.
fn learned_again(
    model: &PipelineModel,
    models: Vec<Option<StreamModel>>,
    data: &DiscreteData,
    what: &str,
) -> Result<PipelineModel, TrainError> {
    let config = &model.config;
    let score = Score::from_display(&model.score).ok_or_else(|| {
        TrainError::Parameters(format!(
            "the model's score '{}' is not one this version names",
            model.score
        ))
    })?;
    let (parents, _) = final_structure(config, data, score)?;
    let network = fit_network(config, &models, data, &parents, score)?;
    let rows = data.total_weight();
    PipelineModel::new(
        config.clone(),
        model.streams.clone(),
        models,
        LearnedNetwork {
            network,
            search: format!("{}; {what} from {rows} rows' states", model.search),
            score,
            pipeline: model.pipeline,
            question_check: model.question_check.clone(),
        },
        rows.round() as usize,
    )
    .map_err(TrainError::Parameters)
}
