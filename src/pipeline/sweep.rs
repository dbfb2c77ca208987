//! An M sweep of one stream, to choose its number of inducing points by eye: the stream
//! retrained at each M of a range — warm from its current fit, as the explorer's retrain does
//! ([`Refit::Warm`]) — with the numbers that tell the Ms apart beside each latent space: the
//! bound per fitted row, the states the network took, the inducing points in use and those
//! away from every row, and the question's held-out ln p(target | evidence). The explorer
//! shows the points side by side (click one to take it); `latentbn render --sweep` writes
//! the same grid as one PNG.

use super::config::PipelineConfig;
use super::error::TrainError;
use super::evaluate::{Extent, evaluate_to};
use super::model::PipelineModel;
use super::train::{Event, Refit, retrain_stream};
use crate::dataset::Dataset;
use std::ops::ControlFlow;

/// The Ms a sweep tries by default.
pub const DEFAULT_MS: [usize; 6] = [4, 8, 12, 16, 24, 32];

/// One M of a sweep.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    pub m: usize,
    /// The run with the stream retrained at this M (the other streams as they were).
    pub model: PipelineModel,
    /// The stream's bound L per fitted row.
    pub bound_per_row: f64,
    /// The stream's number of states in the network.
    pub states: usize,
    /// Inducing points that are the hard state of some training row, and those more than a
    /// lengthscale from every row.
    pub used: usize,
    pub away_from_rows: usize,
    /// Mean over the test rows of ln p(target | evidence) by the network, with hard evidence
    /// (the question's held-out fit; `None` without a question or test rows).
    pub held_out: Option<f64>,
}

/// The Ms of `ms` a sweep of a stream can fit: distinct, increasing, at least 2, at most the
/// rows a fit is over (`fit_rows`, capped by the training rows).
pub fn feasible(ms: &[usize], fit_rows: usize) -> Vec<usize> {
    let mut out: Vec<usize> = ms
        .iter()
        .copied()
        .filter(|&m| m >= 2 && m <= fit_rows)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// `stream` of `model` retrained warm at `m` inducing points (`config` with that M set for
/// the stream), and its numbers; `go_on` is asked between the evaluation's parts.
pub fn sweep_point(
    data: &Dataset,
    config: &PipelineConfig,
    model: &PipelineModel,
    stream: &str,
    m: usize,
    events: &(dyn Fn(Event<'_>) -> ControlFlow<()> + Sync),
    go_on: &dyn Fn() -> bool,
) -> Result<SweepPoint, TrainError> {
    let mut config = config.clone();
    config.stream_overrides_mut(stream).inducing = Some(m);
    let retrained = retrain_stream(data, &config, model, stream, Refit::Warm, events)?;
    let s = retrained
        .stream(stream)
        .map_err(|_| TrainError::UnknownStream(stream.into()))?;
    let glance = evaluate_to(&retrained, data, Extent::Glance, go_on).map_err(|e| match e {
        super::model::QueryError::Cancelled => TrainError::Cancelled,
        other => TrainError::Evaluation(other.to_string()),
    })?;
    let sm = retrained.models[s].as_ref().ok_or(TrainError::Mismatch)?;
    Ok(SweepPoint {
        m,
        bound_per_row: sm.gplvm.fit.elbo / sm.gplvm.fitted_rows() as f64,
        states: retrained.network.vars[s].card(),
        used: sm.with_prior.states_used,
        away_from_rows: sm.with_prior.away_from_rows,
        held_out: glance
            .classification
            .as_ref()
            .and_then(|c| c.network.mean_log_likelihood),
        model: retrained,
    })
}

impl SweepPoint {
    /// The point's title: its M and the states the network took.
    pub fn title(&self) -> String {
        format!("M = {} · K = {}", self.m, self.states)
    }

    /// The numbers under the point's latent space (two lines; the second only with a
    /// question, whose target is `target`).
    pub fn caption(&self, target: Option<&str>) -> String {
        let mut s = format!(
            "{} of {} used · {} away from the rows · bound {:.3}/row",
            self.used, self.m, self.away_from_rows, self.bound_per_row
        );
        if let (Some(ll), Some(t)) = (self.held_out, target) {
            s.push_str(&format!("\nheld-out ln p({t} | evidence) {ll:.3}/row"));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_feasible_ms_are_distinct_increasing_and_within_the_rows() {
        assert_eq!(feasible(&[16, 4, 8, 4, 1, 500], 100), vec![4, 8, 16]);
        assert!(feasible(&[200], 100).is_empty());
    }
}
