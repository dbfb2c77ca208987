//! The discrete data a network learns from: each continuous stream's rows as the states of its
//! GP-LVM (hard, and soft assignments when asked), discrete streams as they are, and a
//! stream's missing cells unobserved.

use super::config::EvidenceMode;
use super::model::{PipelineModel, QueryError, StreamModel};
use super::state_count::merged_state_names;
use crate::bn::{DiscreteData, Variable};
use crate::dataset::{Dataset, StreamValues};
use crate::gplvm::Assignment;
use faer::Mat;

/// The state names of a continuous stream with one state per inducing point (M of them).
pub fn state_names(m: usize) -> Vec<String> {
    (0..m).map(|k| format!("u{k}")).collect()
}

/// The training rows of a continuous stream as an N×D matrix.
pub fn rows_of(data: &Dataset, stream: usize, rows: &[usize]) -> Mat<f64> {
    let d = data.manifest.streams[stream].columns.len();
    let StreamValues::Continuous(v) = &data.values[stream] else {
        panic!("stream {stream} is not continuous")
    };
    Mat::from_fn(rows.len(), d, |i, j| v[rows[i] * d + j])
}

/// The discrete data the network learns from: discrete streams as they are, continuous ones
/// as their training rows' hard states (and their soft assignments when asked).
pub fn discretise(
    data: &Dataset,
    rows: &[usize],
    models: &[Option<StreamModel>],
    mode: EvidenceMode,
) -> DiscreteData {
    let assignments = models
        .iter()
        .map(|m| m.as_ref().map(StreamModel::assign_training))
        .collect();
    of_assignments(data, rows, models, assignments, mode)
}

/// [`discretise`] of rows the model never saw — a shard of a larger data set, new rows: each
/// continuous stream's rows placed with its GP-LVM fixed ([`PipelineModel::assign`]). The
/// states of shards placed apart, their rows concatenated, are the data a network of them
/// all learns from (docs/scale.md, *Past one machine*).
pub fn place_rows(
    model: &PipelineModel,
    data: &Dataset,
    rows: &[usize],
    mode: EvidenceMode,
) -> Result<DiscreteData, QueryError> {
    let assignments = (0..data.values.len())
        .map(|s| match &model.models[s] {
            Some(_) => model.assign(s, rows_of(data, s, rows).as_ref()).map(Some),
            None => Ok(None),
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(of_assignments(data, rows, &model.models, assignments, mode))
}

/// The discrete data of `rows`, with each continuous stream's states on them given.
fn of_assignments(
    data: &Dataset,
    rows: &[usize],
    models: &[Option<StreamModel>],
    assignments: Vec<Option<Assignment>>,
    mode: EvidenceMode,
) -> DiscreteData {
    let mut vars = Vec::new();
    let mut columns = Vec::new();
    let mut soft = Vec::new();
    for (s, spec) in data.manifest.streams.iter().enumerate() {
        match (&models[s], &data.values[s], &assignments[s]) {
            (Some(m), _, Some(a)) => {
                vars.push(Variable {
                    name: spec.name.clone(),
                    states: if m.states.is_some() {
                        merged_state_names(a.soft.ncols())
                    } else {
                        state_names(a.soft.ncols())
                    },
                });
                columns.push(a.hard.iter().map(|&k| k as u32).collect());
                soft.push((mode == EvidenceMode::Soft).then(|| {
                    let (n, k) = (a.soft.nrows(), a.soft.ncols());
                    (0..n * k).map(|t| a.soft[(t / k, t % k)]).collect()
                }));
            }
            (None, StreamValues::Discrete(v), _) => {
                vars.push(Variable {
                    name: spec.name.clone(),
                    states: spec.states.clone(),
                });
                columns.push(rows.iter().map(|&r| v[r]).collect());
                soft.push(None);
            }
            _ => unreachable!("every continuous stream has a model and its states"),
        }
    }
    let mut out = DiscreteData {
        vars,
        columns,
        weights: None,
        soft,
    };
    // A stream missing on a row (a discrete cell, every cell of a continuous stream) is
    // unobserved there: the network's EM fits around it.
    for s in 0..data.values.len() {
        let observed: Vec<bool> = rows.iter().map(|&r| data.observed(s, r)).collect();
        out.mark_unobserved(s, &observed);
    }
    out
}
