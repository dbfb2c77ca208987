//! The discrete data a network learns from: each continuous stream's rows as the states of its
//! GP-LVM (hard, and soft assignments when asked), discrete streams as they are, and a
//! stream's missing cells unobserved.

use super::config::EvidenceMode;
use super::model::{PipelineModel, QueryError, StreamModel, state_likelihood};
use super::state_count::merged_state_names;
use crate::bn::evidence::Evidence;
use crate::bn::{DiscreteData, Variable};
use crate::dataset::{Dataset, StreamValues};
use crate::gplvm::Assignment;
use faer::Mat;
use rayon::prelude::*;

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
/// as their training rows' hard states (and their soft assignments when asked), the streams
/// assigned in parallel (a run reopened at 10⁶ rows spends its seconds here).
pub fn discretise(
    data: &Dataset,
    rows: &[usize],
    models: &[Option<StreamModel>],
    mode: EvidenceMode,
) -> DiscreteData {
    let assignments = models
        .par_iter()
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

/// Row `row`'s evidence on `vars` in `data` (its hard states; a missing cell gives none) with
/// each variable that `likelihoods` gives a matrix for (rows × states, aligned with `data`'s
/// rows) as that row's likelihoods instead: virtual evidence, the question asked with soft
/// evidence.
pub fn soft_evidence<'a>(
    data: &DiscreteData,
    row: usize,
    vars: &[usize],
    likelihoods: impl Fn(usize) -> Option<&'a Mat<f64>>,
) -> Vec<(usize, Evidence)> {
    (data.hard_evidence(row, vars).into_iter())
        .map(|(v, e)| match likelihoods(v) {
            Some(l) => (v, Evidence::Virtual(l.row(row).iter().copied().collect())),
            None => (v, e),
        })
        .collect()
}

/// `data` with the soft columns of the variables that have a state prior (`priors`, per
/// variable: [`StreamModel::state_prior`]) turned from posteriors into likelihoods, for EM's
/// virtual evidence: on each observed row the state weights w_s over Λ_s, renormalised (the
/// E-step multiplies in the network's own p(s | parents); the weights would count Λ twice;
/// [`state_likelihood`]). Unobserved rows stay uniform.
pub fn soft_as_likelihoods(data: &DiscreteData, priors: &[Option<Vec<f64>>]) -> DiscreteData {
    let mut out = data.clone();
    for (v, prior) in priors.iter().enumerate() {
        let (Some(prior), Some(w)) = (prior, &data.soft[v]) else {
            continue;
        };
        let k = prior.len();
        let cells = out.soft[v].as_mut().expect("the same soft column");
        for row in 0..data.n_rows() {
            if data.unobserved(v, row) {
                continue;
            }
            let cell = &mut cells[row * k..(row + 1) * k];
            for (s, c) in cell.iter_mut().enumerate() {
                *c = state_likelihood(w[row * k + s], prior[s]);
            }
            let total: f64 = cell.iter().sum();
            cell.iter_mut().for_each(|c| *c /= total);
        }
    }
    out
}

/// The discrete data of `rows`, with each continuous stream's states on them given.
pub(super) fn of_assignments(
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
                    states: if !m.paper_states() {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::estimate::{Estimator, Rows, fit_parameters_em};

    /// A root state s whose rows carry likelihoods p(x | s) of three kinds, given as the
    /// weights a mixture of prior Λ = (0.8, 0.2) makes of them, and one row unobserved. EM's
    /// p(s) over the likelihoods is the marginal likelihood's fixed point π = mean_n p(s | x_n,
    /// π); over the weights themselves it counts Λ twice and lands elsewhere.
    #[test]
    fn soft_evidence_for_em_is_each_rows_likelihood() {
        let prior = [0.8, 0.2];
        let kinds = [[0.9, 0.1], [0.3, 0.7], [0.5, 0.5]];
        let likelihood: Vec<[f64; 2]> = (0..30).map(|i| kinds[i % 3]).collect();
        let mut weights = Vec::new();
        for l in &likelihood {
            let z = prior[0] * l[0] + prior[1] * l[1];
            weights.extend([prior[0] * l[0] / z, prior[1] * l[1] / z]);
        }
        weights.extend([0.5, 0.5]);
        let n = likelihood.len() + 1;
        let data = DiscreteData {
            vars: vec![Variable {
                name: "s".into(),
                states: merged_state_names(2),
            }],
            columns: vec![vec![0; n]],
            weights: None,
            soft: vec![Some(weights)],
        };
        let converted = soft_as_likelihoods(&data, &[Some(prior.to_vec())]);
        let cells = converted.soft[0].as_ref().unwrap();
        for (i, l) in likelihood.iter().enumerate() {
            let total = l[0] + l[1];
            assert!((cells[2 * i] - l[0] / total).abs() < 1e-12);
        }
        assert_eq!(&cells[2 * (n - 1)..], &[0.5, 0.5]);
        let mut pi = 0.5;
        for _ in 0..2000 {
            let post: f64 = likelihood
                .iter()
                .map(|l| pi * l[0] / (pi * l[0] + (1.0 - pi) * l[1]))
                .sum::<f64>()
                + pi;
            pi = post / n as f64;
        }
        let em = |d: &DiscreteData| {
            let f = fit_parameters_em(
                d,
                &[vec![]],
                Estimator::MaximumLikelihood,
                Rows::Table,
                "n",
                2000,
                0.0,
            )
            .unwrap();
            f.network.cpts[0][0]
        };
        assert!(
            (em(&converted) - pi).abs() < 1e-6,
            "{} {pi}",
            em(&converted)
        );
        assert!((em(&data) - pi).abs() > 0.05, "{} {pi}", em(&data));
    }
}
