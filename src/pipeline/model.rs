//! The trained pipeline: one GP-LVM and latent mixture per continuous stream, the network over
//! all streams, and what it takes to answer questions with them — stored as one sealed file.

use super::config::{PipelineConfig, ScoreName};
use super::rundir::OnLoad;
use crate::bn::Network;
use crate::bn::estimate::Rows;
use crate::bn::evidence::{Evidence, InferenceError};
use crate::bn::inference::Engine;
use crate::bn::score::Score;
use crate::dataset::{StreamKind, StreamSpec};
use crate::gplvm::{Assignment, GplvmModel, Posterior};
use crate::grouping::{Grouping, Hierarchy};
use crate::mixture::Mixture;
use crate::naive::{NaiveBins, NaiveRule, StateGaussians};
use faer::{Mat, MatRef};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Arc;

pub const FORMAT: &str = "latentbn-pipeline";
pub const VERSION: u32 = 1;

/// How well a stream's inducing points work as states (Fig. 1's numbers).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeparationStats {
    pub m: usize,
    pub q: usize,
    /// Final bound L (without the prior's term).
    pub elbo: f64,
    /// Inducing points that are the hard state of at least one training row.
    pub states_used: usize,
    /// Smallest and mean pairwise inducing-point distance, in lengthscale units.
    pub min_separation: f64,
    pub mean_separation: f64,
    /// Mean over training rows of the largest soft-assignment weight (1: crisp states).
    pub mean_max_responsibility: f64,
    /// Inducing points more than one lengthscale from every training row's latent mean
    /// ([`crate::gplvm::assign::away_from_rows`]).
    #[serde(default)]
    pub away_from_rows: usize,
}

impl SeparationStats {
    pub fn of(model: &GplvmModel, assignment: &Assignment) -> Self {
        let n = assignment.hard.len().max(1);
        let crisp: f64 = (0..assignment.soft.nrows())
            .map(|i| {
                (0..assignment.soft.ncols())
                    .map(|k| assignment.soft[(i, k)])
                    .fold(0.0, f64::max)
            })
            .sum();
        SeparationStats {
            m: model.params.m(),
            q: model.params.q(),
            elbo: model.fit.elbo,
            states_used: assignment.states_used(),
            min_separation: model.min_separation(),
            mean_separation: model.mean_separation(),
            mean_max_responsibility: crisp / n as f64,
            away_from_rows: crate::gplvm::assign::away_from_rows(
                model.params.z.as_ref(),
                model.params.x_mean.as_ref(),
                &model.params.lengthscales,
            ),
        }
    }
}

/// One candidate of the automatic choice of M.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AutoMPoint {
    pub m: usize,
    pub states_used: usize,
    pub elbo_per_point: f64,
    pub min_separation: f64,
    /// The mean bound per held-out row (`auto_m.criterion = "held-out"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_out: Option<f64>,
    /// The standard error of the held-out rows' paired differences to the best candidate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_out_se: Option<f64>,
}

/// The automatic choice of Q for one stream (`latent = "auto"`): the exploratory fit's
/// dimension, each of its dimensions' ARD relevance ([`crate::gplvm::ard`], most relevant
/// first, relative to the largest) and the Q fitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatentChoice {
    pub explored: usize,
    /// Rows of the exploratory fit.
    pub rows: usize,
    pub relevance: Vec<f64>,
    pub chosen: usize,
}

/// The automatic choice of M for one stream and the curve it was read from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AutoMCurve {
    pub chosen: usize,
    pub points: Vec<AutoMPoint>,
}

impl AutoMCurve {
    /// Whether the choice read the held-out bound (`auto_m.criterion = "held-out"`).
    pub fn held_out(&self) -> bool {
        self.points.iter().any(|p| p.held_out.is_some())
    }

    /// The curve the choice read, against M: each candidate's mean held-out bound per row
    /// less the best's (0 at the best; the criterion "held-out"), else its states used.
    pub fn read(&self) -> Vec<(usize, f64)> {
        let best = (self.points.iter())
            .filter_map(|p| p.held_out)
            .fold(f64::NEG_INFINITY, f64::max);
        (self.points.iter())
            .map(|p| (p.m, p.held_out.map_or(p.states_used as f64, |h| h - best)))
            .collect()
    }
}

/// One candidate number of states K of a stream, with the other streams at their choice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatesPoint {
    pub k: usize,
    /// The joint criterion (`pipeline::state_count`): the network's score plus the streams'
    /// emission terms; larger is better.
    pub criterion: f64,
    /// The network's part: the score of the best structure over the states.
    pub network: f64,
    /// This stream's emission part (`state_count::Level::emission`; for the sub-mixture
    /// Σ_n log w_n(s_n) + N Ĥ(s) − ½ ln N (M − K)).
    pub emission: f64,
    /// Mean over training rows of the largest state weight.
    pub mean_max_weight: f64,
}

/// The choice of a stream's number of states and the curve it was read from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatesCurve {
    pub chosen: usize,
    pub points: Vec<StatesPoint>,
}

/// One candidate K of an evidence stream in the question's refinement, the other streams at
/// their choice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetPoint {
    pub k: usize,
    /// Σ ln p(target | evidence) over the validation fold, under the network learned from the
    /// other training rows.
    pub log_likelihood: f64,
}

/// How an evidence stream's K was set for the question after J (`pipeline::state_count::refine`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetCurve {
    /// The question's target stream.
    pub target: String,
    pub chosen: usize,
    pub points: Vec<TargetPoint>,
}

/// The network's states of a stream as merged mixture components (see [`crate::grouping`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MergedStates {
    pub hierarchy: Hierarchy,
    /// The number of states in use, a level of the hierarchy.
    pub k: usize,
    /// How J chose K, when it was chosen from data.
    pub curve: Option<StatesCurve>,
    /// How the question then set K, for an evidence stream (`states.refine`).
    #[serde(default)]
    pub target_curve: Option<TargetCurve>,
}

/// The network's states of a stream by a naive rule (`states.rule = "quantile"` or
/// `"kmeans"`): bins of the stream's own columns, in the GP-LVM's model space (the columns not
/// set aside, standardised as the training rows were), and the states' diagonal Gaussians there,
/// which give a row's likelihood of each state (its virtual evidence). The stream's latent
/// `mixture` is then one full-covariance Gaussian per state, fitted to the latent means of the
/// state's training rows, so that answers still go back through the latent space (eq. 9) and
/// a point of the latent view has states.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NaiveStates {
    pub bins: NaiveBins,
    pub emission: StateGaussians,
    /// How J chose K, when it was chosen from data.
    pub curve: Option<StatesCurve>,
    /// How the question then set K, for an evidence stream (`states.refine`).
    pub target_curve: Option<TargetCurve>,
}

impl NaiveStates {
    /// `bins` of the training rows `y` (model space, N×D) with their states' Gaussians, and
    /// the latent mixture of one Gaussian per state over the rows' latent means `latent`
    /// (N×Q; a row that observes nothing of the stream is left out, as the mixture of the
    /// model's own states leaves it).
    pub fn fit(
        bins: NaiveBins,
        y: MatRef<'_, f64>,
        latent: MatRef<'_, f64>,
    ) -> Result<(NaiveStates, Mixture), crate::mixture::MixtureError> {
        let hard = bins.assign(y);
        let emission = StateGaussians::fit(y, &hard, bins.k());
        let (seen, means) = observed_latent(y, latent);
        let mixture = Mixture::of_groups(
            means.as_ref(),
            &seen.iter().map(|&i| hard[i]).collect::<Vec<_>>(),
            bins.k(),
        )?;
        Ok((
            NaiveStates {
                bins,
                emission,
                curve: None,
                target_curve: None,
            },
            mixture,
        ))
    }
}

/// The rows of `y` that observe the stream (in any column) and their latent means (rows of
/// `x_mean`): the points a stream's latent mixture is fitted to — a row that observes nothing
/// sits at the prior's mean, standing for nothing.
pub(super) fn observed_latent(
    y: MatRef<'_, f64>,
    x_mean: MatRef<'_, f64>,
) -> (Vec<usize>, Mat<f64>) {
    let seen: Vec<usize> = (0..y.nrows())
        .filter(|&i| y.row(i).iter().any(|v| !v.is_nan()))
        .collect();
    let means = Mat::from_fn(seen.len(), x_mean.ncols(), |i, q| x_mean[(seen[i], q)]);
    (seen, means)
}

/// A continuous stream's discretisation and its way back to the continuous domain.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StreamModel {
    pub gplvm: GplvmModel,
    pub mixture: Mixture,
    pub with_prior: SeparationStats,
    pub without_prior: Option<SeparationStats>,
    /// The same stream fitted without the prior (same M, seed and iterations), for Fig. 1's
    /// side-by-side view.
    pub without_prior_model: Option<GplvmModel>,
    pub auto_m: Option<AutoMCurve>,
    /// How Q was chosen when `latent = "auto"` explored (`None`: fixed, or D ≤ 2).
    #[serde(default)]
    pub latent_choice: Option<LatentChoice>,
    /// The network's states as groups of the latent mixture's components; `None` (and no
    /// `naive`) is the paper's discretisation (one state per inducing point, by ψ1).
    #[serde(default)]
    pub states: Option<MergedStates>,
    /// The network's states by a naive rule of the stream's columns (then `states` is `None`
    /// and `mixture` has one component per state).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub naive: Option<NaiveStates>,
}

impl StreamModel {
    /// The number of the stream's states in the network.
    pub fn k(&self) -> usize {
        match (&self.naive, &self.states) {
            (Some(n), _) => n.bins.k(),
            (None, Some(s)) => s.k,
            (None, None) => self.gplvm.params.m(),
        }
    }

    /// Whether the stream has the paper's states, one per inducing point by ψ1 (no K of its
    /// own: neither merged nor a naive rule's).
    pub fn paper_states(&self) -> bool {
        self.naive.is_none() && self.states.is_none()
    }

    /// The rule that made the stream's states, as `states.rule` names it.
    pub fn rule_name(&self) -> &'static str {
        match (&self.naive, &self.states) {
            (Some(n), _) => match n.bins.rule() {
                NaiveRule::Quantile => "quantile",
                NaiveRule::Kmeans => "kmeans",
            },
            (None, Some(_)) => "merged",
            (None, None) => "inducing",
        }
    }

    /// How J chose the stream's K, and how the question then set it, when they did.
    pub fn curves(&self) -> (Option<&StatesCurve>, Option<&TargetCurve>) {
        match (&self.naive, &self.states) {
            (Some(n), _) => (n.curve.as_ref(), n.target_curve.as_ref()),
            (None, Some(s)) => (s.curve.as_ref(), s.target_curve.as_ref()),
            (None, None) => (None, None),
        }
    }

    /// The grouping of mixture components into the network's states (one component per
    /// state for a naive rule's).
    pub fn grouping(&self) -> Grouping {
        match (&self.naive, &self.states) {
            (None, Some(s)) => s.hierarchy.level(s.k).clone(),
            _ => Grouping::identity(self.mixture.len()),
        }
    }

    /// States of latent points q(x) = N(mean, diag var) (N×Q each): the summed
    /// responsibilities of each state's mixture components, or with the paper's rule ψ1.
    /// Training rows, test rows and the explorer's hover all go through here, but for a naive
    /// rule's rows, which have their states from their columns ([`Self::assign_rows`]).
    pub fn assign_latent(&self, mean: MatRef<'_, f64>, var: MatRef<'_, f64>) -> Assignment {
        if self.paper_states() {
            return self.gplvm.assign_latent(mean, var);
        }
        let resp = self.mixture.responsibilities(mean, var);
        Assignment::from_weights(self.grouping().weights(resp.as_ref()))
    }

    /// States of rows of the stream: `raw` in the stream's units and `latent`, their q(x*).
    /// A naive rule bins the columns themselves ([`Self::assign_model_space`]); the GP-LVM's
    /// states are those of q(x*).
    pub fn assign_rows(
        &self,
        raw: MatRef<'_, f64>,
        latent: (MatRef<'_, f64>, MatRef<'_, f64>),
    ) -> Assignment {
        match &self.naive {
            Some(_) => self.assign_model_space(self.gplvm.model_space(raw).as_ref()),
            None => self.assign_latent(latent.0, latent.1),
        }
    }

    /// A naive rule's states of rows in the GP-LVM's model space: hard by the bins, weights
    /// the posterior Λ_s p(y | s) / p(y) under the states' Gaussians (Λ_s the state's share of
    /// the training rows), so that [`Self::state_likelihoods`] gives back p(y | s).
    fn assign_model_space(&self, y: MatRef<'_, f64>) -> Assignment {
        let naive = self.naive.as_ref().expect("a naive rule's states");
        let log = naive.emission.log_likelihoods(y);
        let prior = &self.mixture.weights;
        let mut soft = Mat::zeros(y.nrows(), prior.len());
        let mut row = vec![0.0; prior.len()];
        for i in 0..y.nrows() {
            for (s, r) in row.iter_mut().enumerate() {
                *r = prior[s].ln() + log[(i, s)];
            }
            let norm = crate::mixture::log_sum_exp(&row);
            (0..row.len()).for_each(|s| soft[(i, s)] = (row[s] - norm).exp());
        }
        let hard = naive
            .bins
            .assign(y)
            .into_iter()
            .map(|s| s as usize)
            .collect();
        Assignment { soft, hard }
    }

    /// Virtual evidence of latent points (`assignment`, their [`Self::assign_latent`]): the
    /// likelihood p(x | s) of each state, up to a factor per row. A merged state's weight is a
    /// posterior, p(s | x) = Λ_s p(x | s) / p(x) with Λ_s its components' total mixture weight
    /// λ, so the likelihood is the weight over Λ_s; the network multiplies in its own p(s | ·),
    /// and the weight itself would count the state's prior twice. The paper's ψ1 weights carry
    /// no prior and are their own likelihood. A state of zero prior has zero likelihood.
    pub fn state_likelihoods(&self, assignment: &Assignment) -> Mat<f64> {
        let w = &assignment.soft;
        let Some(prior) = self.state_prior() else {
            return w.clone();
        };
        Mat::from_fn(w.nrows(), w.ncols(), |i, s| {
            state_likelihood(w[(i, s)], prior[s])
        })
    }

    /// The prior Λ_s in a merged state's weights: its components' total mixture weight
    /// (`None` for the paper's ψ1 weights, which have none).
    pub fn state_prior(&self) -> Option<Vec<f64>> {
        if self.paper_states() {
            return None;
        }
        let grouping = self.grouping();
        let mut prior = vec![0.0; grouping.k];
        for (j, &s) in grouping.of_component.iter().enumerate() {
            prior[s] += self.mixture.weights[j];
        }
        Some(prior)
    }

    /// States of the training rows.
    pub fn assign_training(&self) -> Assignment {
        if self.naive.is_some() {
            return self.assign_model_space(self.gplvm.y.as_ref());
        }
        let p = &self.gplvm.params;
        self.assign_latent(p.x_mean.as_ref(), p.x_var.as_ref())
    }

    /// The latent mixture's component weights for a distribution `mu` over the states
    /// (eq. 9, through the grouping).
    pub fn component_weights(&self, mu: &[f64]) -> Vec<f64> {
        self.grouping().component_weights(mu, &self.mixture.weights)
    }
}

/// A state's likelihood from its weight (a posterior) and its prior Λ_s, up to the row's
/// factor: w / Λ_s, and 0 for a state of zero prior
/// ([`StreamModel::state_likelihoods`]; the training rows' EM, `discrete::soft_as_likelihoods`).
pub fn state_likelihood(weight: f64, prior: f64) -> f64 {
    if prior > 0.0 { weight / prior } else { 0.0 }
}

/// Samples of a continuous stream decoded through the GP.
#[derive(Clone, Debug)]
pub struct Decoded {
    /// Latent samples (K×Q).
    pub latent: Mat<f64>,
    /// Predictive means in the stream's units (K×D).
    pub mean: Mat<f64>,
    /// Predictive variances in the stream's units (K×D; the GP's variance, with noise, scaled
    /// by each column's variance).
    pub variance: Mat<f64>,
}

/// What queries need beyond the stored parameters; rebuilt on load.
#[derive(Debug)]
struct Runtime {
    engine: Engine,
    posteriors: Vec<Option<Posterior>>,
}

/// Why a question cannot be answered.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    #[error("no stream is called '{0}'")]
    UnknownStream(String),
    #[error("stream '{0}' is discrete: it has no GP-LVM")]
    NotContinuous(String),
    #[error("'{state}' is not a state of stream '{stream}' ({known})")]
    UnknownState {
        stream: String,
        state: String,
        known: String,
    },
    #[error("stream '{stream}' has {expected} columns, the observation has {found} values")]
    Dimension {
        stream: String,
        expected: usize,
        found: usize,
    },
    #[error("stream '{0}': an observation needs finite values (NaN: a missing cell), at least one")]
    BadObservation(String),
    #[error(transparent)]
    Inference(#[from] InferenceError),
    #[error("the GP posterior of stream '{0}' is not positive definite")]
    Posterior(String),
    #[error("structure search: {0}")]
    Search(String),
    #[error("cancelled")]
    Cancelled,
}

/// How the states and the network of a model were chosen together: with table CPTs (J by
/// BIC, the network's score by held-out log-likelihood) or with tree CPTs (J and the network by
/// BIC-tree).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pipeline {
    #[default]
    Tables,
    Trees,
}

impl Pipeline {
    /// The score of the states' criterion J and of the question's refinement of K under this
    /// pipeline: for tables the configured score, BIC when it is "auto" (J is a description
    /// length); for trees BIC-tree. The report's baselines choose their K under it too.
    pub fn states_score(self, config: &PipelineConfig) -> Score {
        match (self, config.bn.score) {
            (Pipeline::Trees, _) => Score::BicTree,
            (Pipeline::Tables, ScoreName::Auto | ScoreName::Bic) => Score::Bic,
            (Pipeline::Tables, ScoreName::Bdeu) => Score::Bdeu(config.bn.ess),
            (Pipeline::Tables, ScoreName::BicTree) => Score::BicTree,
            (Pipeline::Tables, ScoreName::BdeuTree) => Score::BdeuTree(config.bn.ess),
        }
    }
}

/// The network a run learned over the streams' states, and how it learned it.
pub(crate) struct LearnedNetwork {
    pub network: Network,
    /// How the structure was found ([`PipelineModel::search`]).
    pub search: String,
    /// The score it was learned with; its CPT rows are tied as [`Rows::of`] it.
    pub score: Score,
    pub pipeline: Pipeline,
    pub question_check: Option<QuestionCheck>,
}

/// The question asked of the validation fold both ways (`PipelineModel::question_check`):
/// Σ ln p(target | evidence) over the fold's rows whose target is observed, by the network
/// learned without the fold, with each evidence stream's hard state and with its states'
/// likelihoods as virtual evidence — which of the two the run's own data favour for the
/// question (docs/notebook.md, variant E).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuestionCheck {
    pub rows: usize,
    pub hard: f64,
    pub soft: f64,
}

impl QuestionCheck {
    /// Whether the fold favours soft evidence: its sum is larger (ties to hard).
    pub fn favours_soft(&self) -> bool {
        self.soft > self.hard
    }

    /// The evidence the fold favours, by name.
    pub fn favoured(&self) -> &'static str {
        if self.favours_soft() { "soft" } else { "hard" }
    }
}

/// A trained pipeline.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PipelineModel {
    pub format: String,
    pub version: u32,
    pub config: PipelineConfig,
    pub streams: Vec<StreamSpec>,
    /// Aligned with `streams`; `None` for discrete streams.
    pub models: Vec<Option<StreamModel>>,
    pub network: Network,
    /// How the structure was found, e.g. "exact search, BIC, at most 3 parents".
    pub search: String,
    /// The score the structure was learned with, e.g. `bdeu(ess=50)` (empty in a model saved
    /// before it was recorded).
    #[serde(default)]
    pub score: String,
    /// Which of `score = "auto"`'s pipelines the model is (tables for a model saved before
    /// trees were weighed); a retrain of one stream keeps it.
    #[serde(default)]
    pub pipeline: Pipeline,
    /// How the network's CPT rows are tied: by each family's tree when the score was
    /// `bic-tree` or `bdeu-tree` (the evaluation fits the generator's structure the same way).
    #[serde(default)]
    pub rows: Rows,
    pub train_rows: usize,
    /// The question asked of the validation fold with hard and with soft evidence (`None`
    /// without a question, or in a model saved before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub question_check: Option<QuestionCheck>,
    #[serde(default)]
    pub checksum: String,
    #[serde(skip)]
    runtime: Option<Arc<Runtime>>,
}

impl PipelineModel {
    /// Assembles a trained model and prepares it for queries.
    pub(crate) fn new(
        config: PipelineConfig,
        streams: Vec<StreamSpec>,
        models: Vec<Option<StreamModel>>,
        learned: LearnedNetwork,
        train_rows: usize,
    ) -> Result<Self, String> {
        let mut m = PipelineModel {
            format: FORMAT.into(),
            version: VERSION,
            config,
            streams,
            models,
            network: learned.network,
            search: learned.search,
            score: learned.score.to_string(),
            pipeline: learned.pipeline,
            rows: Rows::of(learned.score),
            train_rows,
            question_check: learned.question_check,
            checksum: String::new(),
            runtime: None,
        };
        m.prepare(&mut |_, _| ControlFlow::Continue(()))
            .map_err(|e| e.unwrap_or_else(|| "cancelled".into()))?;
        Ok(m)
    }

    /// Rebuilds the inference engine (the junction tree, or per-query elimination where the
    /// tree would be too large), the GP posteriors and the mixtures' factors, the streams in
    /// parallel; `progress` hears of the start and the end (it cannot stop the streams once
    /// started); `Err(None)`: cancelled by it.
    fn prepare(&mut self, progress: OnLoad<'_>) -> Result<(), Option<String>> {
        if progress("posteriors", 0.0).is_break() {
            return Err(None);
        }
        let posteriors = self
            .streams
            .par_iter()
            .zip(&mut self.models)
            .map(|(s, m)| match m {
                None => Ok(None),
                Some(m) => {
                    let named = |e: &dyn std::fmt::Display| format!("stream '{}': {e}", s.name);
                    m.mixture.prepare().map_err(|e| named(&e))?;
                    m.gplvm.posterior().map(Some).map_err(|e| named(&e))
                }
            })
            .collect::<Result<Vec<_>, String>>()?;
        if progress("posteriors", 1.0).is_break() {
            return Err(None);
        }
        self.network.validate()?;
        self.runtime = Some(Arc::new(Runtime {
            engine: Engine::new(&self.network),
            posteriors,
        }));
        Ok(())
    }

    /// How the network's queries are answered.
    pub(crate) fn engine(&self) -> &Engine {
        &self.runtime().engine
    }

    fn runtime(&self) -> &Runtime {
        self.runtime
            .as_ref()
            .expect("a loaded or trained model is prepared")
    }

    /// Writes the model atomically, sealed with its checksum.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        crate::sealed::save(self, path)
    }

    /// Reads, checks and prepares a model file.
    pub fn load(path: &Path) -> Result<Self, crate::sealed::LoadError> {
        Self::load_with(path, &mut |_, _| ControlFlow::Continue(()))
    }

    /// [`Self::load`] telling `progress` how far it is: `(file name, bytes read / size)` as
    /// the file streams in, then `("posteriors", 0)` and `("posteriors", 1)` around the GP
    /// posteriors built in parallel; `Break` cancels.
    pub fn load_with(path: &Path, progress: OnLoad<'_>) -> Result<Self, crate::sealed::LoadError> {
        let file = path.display().to_string();
        let name = path
            .file_name()
            .map_or(file.clone(), |n| n.to_string_lossy().into_owned());
        let model: Self = crate::sealed::load_streamed(path, &mut |done, total| {
            progress(&name, done as f64 / total.max(1) as f64)
        })?;
        model.prepared(file, progress)
    }

    /// The model file's text, sealed with its checksum, as [`Self::save`] writes it (the
    /// Python package pickles a model so).
    pub fn to_text(&self) -> std::io::Result<String> {
        crate::sealed::to_text(self)
    }

    /// Reads, checks and prepares model-file text; `file` names the source in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, crate::sealed::LoadError> {
        let model: Self = crate::sealed::parse(text, file)?;
        model.prepared(file.to_string(), &mut |_, _| ControlFlow::Continue(()))
    }

    /// This model read from `file`, prepared ([`Self::prepare`]).
    fn prepared(
        mut self,
        file: String,
        progress: OnLoad<'_>,
    ) -> Result<Self, crate::sealed::LoadError> {
        match self.prepare(progress) {
            Ok(()) => Ok(self),
            Err(None) => Err(crate::sealed::LoadError::Cancelled { file }),
            Err(Some(detail)) => Err(crate::sealed::LoadError::Invalid {
                file,
                what: "pipeline model",
                detail,
            }),
        }
    }

    /// Index of a stream by name.
    pub fn stream(&self, name: &str) -> Result<usize, QueryError> {
        self.streams
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| QueryError::UnknownStream(name.into()))
    }

    /// The model of a continuous stream.
    pub fn continuous(&self, stream: usize) -> Result<&StreamModel, QueryError> {
        self.models[stream]
            .as_ref()
            .ok_or_else(|| QueryError::NotContinuous(self.streams[stream].name.clone()))
    }

    /// The state index called `state` of a stream.
    pub fn state(&self, stream: usize, state: &str) -> Result<usize, QueryError> {
        let states = &self.network.vars[stream].states;
        states
            .iter()
            .position(|s| s == state)
            .ok_or_else(|| QueryError::UnknownState {
                stream: self.streams[stream].name.clone(),
                state: state.into(),
                known: states.join(", "),
            })
    }

    /// Whether `data` holds this model's streams — the same names in the same order, of the
    /// same kinds, with the same columns and states — as rows to place must; the first
    /// difference, in words.
    pub fn check_data(&self, data: &crate::dataset::Dataset) -> Result<(), String> {
        let (ours, theirs) = (&self.streams, &data.manifest.streams);
        if ours.len() != theirs.len() {
            return Err(format!(
                "{} streams, where the model has {}",
                theirs.len(),
                ours.len()
            ));
        }
        for (m, d) in ours.iter().zip(theirs) {
            let what = if m.name != d.name {
                "name"
            } else if m.kind != d.kind {
                "kind"
            } else if m.columns != d.columns {
                "columns"
            } else if m.states != d.states {
                "states"
            } else {
                continue;
            };
            return Err(format!(
                "stream '{}' is not the model's stream '{}' (its {what} differ)",
                d.name, m.name
            ));
        }
        Ok(())
    }

    /// The stream the model's question predicts (`[evaluate] target`, resolved at training),
    /// when it has one.
    pub fn target(&self) -> Option<usize> {
        (self.config.evaluate.target.as_deref()).and_then(|t| self.stream(t).ok())
    }

    /// q(x*) = N(mean, diag var) of raw observations (rows, in the stream's units) of a
    /// continuous stream, with the GP-LVM fixed.
    pub fn place(
        &self,
        stream: usize,
        raw: MatRef<'_, f64>,
    ) -> Result<(Mat<f64>, Mat<f64>), QueryError> {
        let m = self.continuous(stream)?;
        let d = self.streams[stream].columns.len();
        if raw.ncols() != d {
            return Err(QueryError::Dimension {
                stream: self.streams[stream].name.clone(),
                expected: d,
                found: raw.ncols(),
            });
        }
        m.gplvm
            .infer_new(raw)
            .map_err(|_| QueryError::Posterior(self.streams[stream].name.clone()))
    }

    /// States of raw observations (rows, in the stream's units) of a continuous stream.
    pub fn assign(&self, stream: usize, raw: MatRef<'_, f64>) -> Result<Assignment, QueryError> {
        let (mean, var) = self.place(stream, raw)?;
        Ok(self
            .continuous(stream)?
            .assign_rows(raw, (mean.as_ref(), var.as_ref())))
    }

    /// The GP posterior of a continuous stream's GP-LVM (with the prior), built when the model
    /// was loaded or trained: what its latent figure's variance background predicts from.
    pub fn gp_posterior(&self, stream: usize) -> Result<&Posterior, QueryError> {
        self.continuous(stream)?;
        Ok(self.runtime().posteriors[stream]
            .as_ref()
            .expect("continuous streams have posteriors"))
    }

    /// The posterior over the states of `target` given the evidence.
    pub fn posterior(
        &self,
        evidence: &[(usize, Evidence)],
        target: usize,
    ) -> Result<Vec<f64>, QueryError> {
        Ok(self.engine().posterior(evidence, target)?)
    }

    /// The posterior of every stream given the evidence (the explorer's posterior bars): one
    /// junction-tree propagation, or one elimination per stream where the tree is too large.
    pub fn marginals(&self, evidence: &[(usize, Evidence)]) -> Result<Vec<Vec<f64>>, QueryError> {
        let all: Vec<usize> = (0..self.streams.len()).collect();
        Ok(self.engine().marginals(evidence, &all)?)
    }

    /// `count` samples of a continuous stream given a distribution `mu` over its states (eq. 9),
    /// decoded through the GP into the stream's units.
    pub fn decode<R: Rng>(
        &self,
        stream: usize,
        mu: &[f64],
        count: usize,
        rng: &mut R,
    ) -> Result<Decoded, QueryError> {
        let m = self.continuous(stream)?;
        let latent = m.mixture.sample(&m.component_weights(mu), count, rng);
        let post = self.runtime().posteriors[stream]
            .as_ref()
            .expect("continuous streams have posteriors");
        let pred = post.predict(latent.as_ref(), true);
        let (mean, variance) = m.gplvm.to_raw_units(pred.mean.as_ref(), &pred.variance);
        Ok(Decoded {
            latent,
            mean,
            variance,
        })
    }

    /// log p(y | μ) of an observation `y` (the stream's units) under the conditional mixture
    /// taken through the GP, by Monte Carlo over `count` latent samples:
    /// p(y | μ) ≈ (1/K) Σ_s N(y | f̄(x_s), diag v(x_s)), x_s ~ Σ_k μ_k N(u_k, Σ_k), with f̄ and
    /// v the GP's predictive mean and variance (noise included).
    pub fn log_density<R: Rng>(
        &self,
        stream: usize,
        mu: &[f64],
        y: &[f64],
        count: usize,
        rng: &mut R,
    ) -> Result<f64, QueryError> {
        let d = self.streams[stream].columns.len();
        if y.len() != d {
            return Err(QueryError::Dimension {
                stream: self.streams[stream].name.clone(),
                expected: d,
                found: y.len(),
            });
        }
        let s = self.decode(stream, mu, count, rng)?;
        let terms: Vec<f64> = (0..count)
            .map(|i| {
                (0..d)
                    .map(|j| {
                        let v = s.variance[(i, j)];
                        -0.5 * ((2.0 * std::f64::consts::PI * v).ln()
                            + (y[j] - s.mean[(i, j)]).powi(2) / v)
                    })
                    .sum::<f64>()
            })
            .collect();
        Ok(crate::mixture::log_sum_exp(&terms) - (count as f64).ln())
    }

    /// Evidence from `stream=value` pairs: a state name, or for a continuous stream an observed
    /// vector `v1:v2:…` in the stream's units (mapped to its state through q(x*)).
    pub fn evidence(
        &self,
        pairs: &std::collections::BTreeMap<String, String>,
    ) -> Result<Vec<(usize, Evidence)>, QueryError> {
        pairs
            .iter()
            .map(|(name, value)| {
                let s = self.stream(name)?;
                if let Ok(k) = self.state(s, value) {
                    return Ok((s, Evidence::Hard(k)));
                }
                // A continuous vector's `NA` (or empty) entry is a missing cell; at least one
                // must be observed.
                let numbers: Option<Vec<f64>> = value
                    .split(':')
                    .map(|x| match x.trim() {
                        "" | "NA" | "N/A" => Some(f64::NAN),
                        x => x.parse().ok().filter(|v: &f64| v.is_finite()),
                    })
                    .collect();
                match numbers {
                    Some(v) if self.is_continuous(s) && v.iter().any(|x| !x.is_nan()) => {
                        Ok((s, self.observed(s, &v)?))
                    }
                    _ => Err(self.state(s, value).expect_err("not a state")),
                }
            })
            .collect()
    }

    /// Evidence on continuous `stream` from an observed vector in its units (NaN: a missing
    /// cell; at least one observed): the state its q(x*) is assigned, or each state's
    /// likelihood at it where the question takes soft evidence ([`Self::soft_question`]).
    pub fn observed(&self, stream: usize, values: &[f64]) -> Result<Evidence, QueryError> {
        let name = || self.streams[stream].name.clone();
        if !self.is_continuous(stream) {
            return Err(QueryError::NotContinuous(name()));
        }
        if values.iter().any(|x| x.is_infinite()) || values.iter().all(|x| x.is_nan()) {
            return Err(QueryError::BadObservation(name()));
        }
        let row = Mat::from_fn(1, values.len(), |_, j| values[j]);
        let a = self.assign(stream, row.as_ref())?;
        if self.soft_question() {
            let l = self.continuous(stream)?.state_likelihoods(&a);
            return Ok(Evidence::Virtual(l.row(0).iter().copied().collect()));
        }
        Ok(Evidence::Hard(a.hard[0]))
    }

    /// Whether the question takes an observed continuous stream as its states' likelihoods
    /// (soft) rather than its hard state: `evaluate.evidence`, "auto" resolved by the
    /// validation fold ([`QuestionCheck::favoured`]; hard without a check).
    pub fn soft_question(&self) -> bool {
        use super::config::QuestionEvidence;
        match self.config.evaluate.evidence {
            QuestionEvidence::Hard => false,
            QuestionEvidence::Soft => true,
            QuestionEvidence::Auto => self
                .question_check
                .as_ref()
                .is_some_and(QuestionCheck::favours_soft),
        }
    }

    /// Whether a stream is continuous.
    pub fn is_continuous(&self, stream: usize) -> bool {
        self.streams[stream].kind == StreamKind::Continuous
    }
}

impl crate::sealed::Sealed for PipelineModel {
    const FORMAT: &'static str = FORMAT;
    const VERSION: u32 = VERSION;
    const WHAT: &'static str = "pipeline model";

    fn checksum_mut(&mut self) -> &mut String {
        &mut self.checksum
    }
    fn checksum(&self) -> &str {
        &self.checksum
    }

    /// Consistency of the parts (the runtime is rebuilt by [`PipelineModel::load`]).
    fn check(&self) -> Result<(), String> {
        if self.models.len() != self.streams.len() || self.network.vars.len() != self.streams.len()
        {
            return Err("streams, stream models and network variables differ in number".into());
        }
        for (s, m) in self.streams.iter().zip(&self.models) {
            if (s.kind == StreamKind::Continuous) != m.is_some() {
                return Err(format!("stream '{}' has the wrong kind of model", s.name));
            }
        }
        Ok(())
    }
}
