//! The test rows through a trained model: each stream's states on the rows (a continuous
//! stream mapped through its GP-LVM's q(x*) once), as hard and virtual evidence, and the
//! target's posteriors given them.

use crate::bn::DiscreteData;
use crate::bn::evidence::Evidence;
use crate::bn::inference::Engine;
use crate::dataset::{Dataset, MISSING, StreamValues};
use crate::pipeline::discrete::rows_of;
use crate::pipeline::model::{PipelineModel, QueryError};
use faer::Mat;
use rayon::prelude::*;

/// The given rows' evidence on the given streams, both ways from one mapping of each
/// continuous stream through its GP-LVM's q(x*): discrete streams as their state everywhere;
/// continuous ones as their hard state in `hard` and as virtual evidence (each state's
/// likelihood, [`crate::pipeline::model::StreamModel::state_likelihoods`]) in `soft`.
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
/// stream each state's likelihood (rows × states), the row's virtual evidence.
pub(crate) struct StreamStates {
    pub stream: usize,
    pub hard: Vec<usize>,
    /// Per row, whether the stream is observed there (a missing stream gives no evidence).
    pub observed: Vec<bool>,
    pub likelihoods: Option<Mat<f64>>,
    /// A continuous stream's q(x*) = N(mean, diag var) (rows × Q each).
    pub latent: Option<(Mat<f64>, Mat<f64>)>,
}

/// The states of `rows` on each of `streams`, each continuous stream mapped through its
/// GP-LVM's q(x*) once.
pub(super) fn row_states(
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
                    likelihoods: None,
                    latent: None,
                },
                StreamValues::Continuous(_) => {
                    let raw = rows_of(data, s, rows);
                    let (mean, var) = model.place(s, raw.as_ref())?;
                    let stream = model.continuous(s)?;
                    let a = stream.assign_rows(raw.as_ref(), (mean.as_ref(), var.as_ref()));
                    StreamStates {
                        stream: s,
                        likelihoods: Some(stream.state_likelihoods(&a)),
                        hard: a.hard,
                        observed: rows.iter().map(|&r| data.observed(s, r)).collect(),
                        latent: Some((mean, var)),
                    }
                }
            })
        })
        .collect()
}

/// The evidence of `n` rows on the streams of `states` (see [`RowEvidence`]).
pub(super) fn evidence_of<'a>(
    states: impl IntoIterator<Item = &'a StreamStates>,
    n: usize,
) -> RowEvidence {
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
                match &st.likelihoods {
                    Some(m) => Evidence::Virtual(m.row(i).iter().copied().collect()),
                    None => Evidence::Hard(st.hard[i]),
                },
            ));
        }
    }
    RowEvidence { hard, soft }
}

/// The posteriors of `target` given each row's evidence, in the network of `engine`.
pub(crate) fn posteriors(
    engine: &Engine,
    evidence: &[Vec<(usize, Evidence)>],
    target: usize,
) -> Result<Vec<Vec<f64>>, QueryError> {
    evidence
        .par_iter()
        .map(|e| Ok(engine.posterior(e, target)?))
        .collect()
}

/// The hard states of every stream (`states` in stream order) as discrete data over the
/// network's variables.
pub(super) fn discrete_states(model: &PipelineModel, states: &[StreamStates]) -> DiscreteData {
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
