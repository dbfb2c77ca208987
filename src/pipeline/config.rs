//! What a run does: GP-LVM options per stream, the network's learning options, and the
//! evaluation settings — with defaults for everything, read from TOML.
//!
//! ```toml
//! seed = 0
//! [gplvm]              # every continuous stream
//! latent = 2           # Q: a whole number | "auto" (the dimensions ARD keeps of an exploratory fit)
//! latent_max = 4       # the exploratory fit's Q ("auto"; at most the stream's columns)
//! inducing = 16        # the GP's resolution: inducing points = latent mixture components
//! iters = 1000
//! prior = true
//! prior_beta = 10.0
//! prior_width = 0.5    # θ_U, in the kernel's lengthscales
//! compare_without_prior = true
//! fit_rows = 4000      # rows a fit is over; the others are placed as new points
//! wide_columns = 32    # a stream of at least so many columns is fitted at wide_latent and wide_inducing (0: never)
//! wide_latent = 4
//! wide_inducing = 32
//! [streams.fcfg]       # one stream's overrides (any key of [gplvm], and `states`)
//! inducing = 12
//! states = 6           # fixes this stream's number of states
//! [states]             # the network's states of the continuous streams
//! rule = "merged"      # "merged": groups of mixture components | "inducing": one per inducing point (the paper) | "quantile" | "kmeans" (naive bins of the stream itself)
//! automatic = true     # choose each stream's number of states K with the network
//! candidates = [2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32]  # at most the stream's M
//! count = 8            # K of every stream when not automatic
//! sweeps = 2           # rounds of the choice over all streams
//! refine = true        # then each evidence stream's K by the held-out fold's ln p(target | evidence), from J's K (below it by coarser_se)
//! refine_folds = 1     # of five folds, summed (5: five-fold cross-validation)
//! coarser_se = 2.0     # fewer states than J's only when the folds gain more than so many standard errors (0: never)
//! emission = "auto"    # J's emission of a merged state: "auto" ("rows" for a one-column stream, else "mixture") | "mixture" (its components) | "gaussian" (one Gaussian of the latent means) | "rows" (one of the state's rows)
//! merge = "auto"       # merge of components into states: "auto" ("ward" for a one-column stream, else "runnalls") | "runnalls" (KL bound) | "ward" (within-state scatter, k-means')
//! one_column = "components"  # a one-column stream's states: every mixture component, K = M | "inducing" (every inducing point by ψ1, K = M) | "chosen" (J, as any stream)
//! fit_means = true     # EM moves the mixture's means off the inducing points (false: eq. 8)
//! [bn]
//! score = "auto"       # "auto" (tables or trees by the target's held-out likelihood, below) | "bic" | "bdeu" | "bic-tree" | "bdeu-tree" (with ess)
//! ess = 10.0           # BDeu's equivalent sample size (score)
//! search = "auto"      # "auto" (exact up to 20 streams) | "exact" | "hill-climb"
//! max_parents = 3
//! bootstrap = 0        # resamples: the final structure keeps the pairs joined in at least half (0: off)
//! evidence = "hard"    # "hard" | "soft" (EM with each row's state likelihoods as virtual evidence)
//! parameter_ess = 1.0  # BDeu smoothing of the CPTs
//! [auto_m]             # choosing each stream's M from a sweep (off: M is the GP's resolution)
//! enabled = false
//! criterion = "used"   # "used": the largest M whose points are nearly all states | "held-out": the smallest M within a standard error of the best held-out bound
//! candidates = [4, 6, 8, 10, 12, 16]
//! iters = 300
//! used_fraction = 0.9
//! [evaluate]
//! target = "task"     # default: the dataset's question (streams.json)
//! evidence_groups = ["A", "O"]
//! position = "upos"
//! neighbours = 5
//! samples = 400
//! sphere_points = 256
//! discretisers = true  # the paper's, equal-frequency and k-means states under the same search
//! evidence = "auto"    # an observed continuous stream in the question: "auto" (what the validation fold favours) | "hard" | "soft"
//! ```

use crate::dataset::{Manifest, StreamKind, StreamSpec};
use crate::gplvm::SeparationPrior;
pub use crate::grouping::Merge;
use crate::naive::NaiveRule;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// GP-LVM options of one continuous stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StreamOptions {
    pub latent: Latent,
    /// With `latent = "auto"`, the exploratory fit's latent dimension (at most the columns).
    pub latent_max: usize,
    pub inducing: usize,
    pub iters: usize,
    pub prior: bool,
    pub prior_beta: f64,
    pub prior_width: f64,
    /// Also fit the stream without the prior, for the Fig. 1 comparison.
    pub compare_without_prior: bool,
    /// Fit on at most this many training rows, drawn at random, and place the others as new
    /// points with the model fixed (`gplvm::TrainOptions::fit_rows`).
    pub fit_rows: usize,
    /// A stream of at least this many columns is *wide*: it is fitted at `wide_latent` and
    /// `wide_inducing` in place of `latent` (when that is a number) and `inducing`, unless its
    /// own overrides set them (0: no stream is wide). For views of tens to hundreds of columns,
    /// where a latent plane and 16 points hold too little: on the digits' 28 splits of the
    /// record the default 32 raised the accuracy by 0.80 points (interval 0.45–1.14), and on
    /// eight fresh splits by 0.77, lower on none (docs/notebook.md, variant W). No stream of
    /// the grasp, generated or Sachs data is this wide.
    pub wide_columns: usize,
    pub wide_latent: usize,
    pub wide_inducing: usize,
}

impl Default for StreamOptions {
    fn default() -> Self {
        let p = SeparationPrior::default();
        StreamOptions {
            latent: Latent::Fixed(2),
            latent_max: 4,
            inducing: 16,
            iters: 1000,
            prior: true,
            prior_beta: p.beta,
            prior_width: p.width,
            compare_without_prior: true,
            fit_rows: DEFAULT_FIT_ROWS,
            wide_columns: 32,
            wide_latent: 4,
            wide_inducing: 32,
        }
    }
}

/// The rows a GP-LVM fit is over by default: the cost of a fit is linear in its rows, while
/// the GP's global parameters (M×Q inducing inputs, Q lengthscales, two variances) are a few
/// dozen numbers — 250 rows per inducing point at the default M = 16. Decided before any run
/// was measured with it (docs/method.md, *Many rows*); worlds up to 4 000 training rows are
/// fitted as before.
pub const DEFAULT_FIT_ROWS: usize = 4000;

/// A stream's latent dimension Q (never more than its columns, Q ≤ D).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Latent {
    /// A stream of D ≤ 2 columns gets Q = D; a wider one is first fitted at
    /// Q = min(D, `latent_max`) on a sample of its rows, then at the number of dimensions that
    /// fit's ARD keeps, at least two ([`crate::gplvm::ard`]; Titsias & Lawrence 2010, §5).
    Auto,
    Fixed(usize),
}

impl Latent {
    /// The fixed Q capped at the stream's `columns`; `None` when it is to be chosen.
    pub fn fixed(self, columns: usize) -> Option<usize> {
        match self {
            Latent::Fixed(q) => Some(q.min(columns)),
            Latent::Auto => None,
        }
    }
}

impl Serialize for Latent {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Latent::Auto => s.serialize_str("auto"),
            Latent::Fixed(q) => s.serialize_u64(*q as u64),
        }
    }
}

impl<'de> Deserialize<'de> for Latent {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(usize),
            Text(String),
        }
        match Raw::deserialize(d) {
            Ok(Raw::Number(q)) => Ok(Latent::Fixed(q)),
            Ok(Raw::Text(t)) if t == "auto" => Ok(Latent::Auto),
            Ok(Raw::Text(t)) => Err(serde::de::Error::custom(format!(
                "latent must be \"auto\" or a whole number, not \"{t}\""
            ))),
            Err(_) => Err(serde::de::Error::custom(
                "latent must be \"auto\" or a whole number",
            )),
        }
    }
}

/// Per-stream overrides: any subset of [`StreamOptions`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamOverrides {
    pub latent: Option<Latent>,
    pub latent_max: Option<usize>,
    pub inducing: Option<usize>,
    pub iters: Option<usize>,
    pub prior: Option<bool>,
    pub prior_beta: Option<f64>,
    pub prior_width: Option<f64>,
    pub compare_without_prior: Option<bool>,
    pub fit_rows: Option<usize>,
    /// The stream's number of states in the network (fixes it; not with the paper's rule).
    pub states: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScoreName {
    /// Tables: the states by J with BIC, then BIC, BDeu at an ess of
    /// `pipeline::selection::ESS_GRID` or BIC with tree CPTs, whichever structure learned on four
    /// fifths of the training rows gives the other fifth the highest log-likelihood. With
    /// automatic states and an evaluation target among the streams, trees too — the states by
    /// J with BIC-tree and tree CPTs — and of the two the one that gives the held-out fifth's
    /// target the higher log-likelihood given its evidence.
    Auto,
    Bic,
    Bdeu,
    /// BIC of CPTs as decision trees over the parents' states (`bn::tree`).
    #[serde(rename = "bic-tree")]
    BicTree,
    /// BDeu (at `ess`) of CPTs as decision trees over the parents' states.
    #[serde(rename = "bdeu-tree")]
    BdeuTree,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SearchName {
    Auto,
    Exact,
    HillClimb,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvidenceMode {
    Hard,
    Soft,
}

/// How a continuous stream's rows become the network's states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StateRule {
    /// Groups of the latent mixture's components, weights from their responsibilities
    /// ([`crate::grouping`]).
    Merged,
    /// One state per inducing point, weights from ψ1 (the paper's discretisation).
    Inducing,
    /// Equal-frequency bins of the stream's first principal component ([`NaiveRule::Quantile`]).
    Quantile,
    /// k-means on the standardised stream ([`NaiveRule::Kmeans`]).
    Kmeans,
}

impl StateRule {
    /// The naive discretiser of a naive rule (`None`: the GP-LVM's states).
    pub fn naive(self) -> Option<NaiveRule> {
        match self {
            StateRule::Quantile => Some(NaiveRule::Quantile),
            StateRule::Kmeans => Some(NaiveRule::Kmeans),
            StateRule::Merged | StateRule::Inducing => None,
        }
    }

    /// Whether the rule's number of states is chosen (J, then the question) or fixed by
    /// `states.count` and a stream's `states`: every rule but the paper's, whose states are
    /// its inducing points.
    pub fn has_k(self) -> bool {
        self != StateRule::Inducing
    }
}

/// The emission p(x | s) of a merged state in the criterion J ([`super::state_count`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Emission {
    /// `Rows` for a one-dimensional latent space (a one-column stream), `Mixture` otherwise.
    Auto,
    /// The state's sub-mixture of the latent mixture's components: ln p(x) does not depend
    /// on K, and J sees the states' blur.
    Mixture,
    /// One diagonal Gaussian per state over the stream's latent means, as the naive rules'
    /// emission over their columns.
    Gaussian,
    /// A row given its state is one of the state's N_s rows, ln p(x | s) = −ln N_s (Friedman
    /// & Goldszmidt 1996): J rewards no resolution and charges no blur, so a stream has as
    /// many states as the network pays for.
    Rows,
}

/// The network's states of the continuous streams.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StatesOptions {
    pub rule: StateRule,
    /// Choose each stream's K by the joint criterion of `pipeline::state_count`.
    pub automatic: bool,
    /// The K tried (those above a stream's M are left out).
    pub candidates: Vec<usize>,
    /// K of every stream when not automatic (capped at its M).
    pub count: usize,
    /// Rounds of the choice over all streams.
    pub sweeps: usize,
    /// After J, set each continuous evidence stream's K (one pass, in stream order; J's K or
    /// more, fewer by `coarser_se`) by the validation fold's Σ ln p(target | evidence), when the
    /// evaluation's target is a stream (`pipeline::state_count::refine`).
    pub refine: bool,
    /// Folds of the five the refinement's held-out ln p(target | evidence) is summed over
    /// (1: one validation fifth; 5: five-fold cross-validation).
    pub refine_folds: usize,
    /// The refinement takes fewer states than J's only when the folds' Σ ln p(target |
    /// evidence) gains more than this many standard errors of the per-row differences over the
    /// best at J's K or above; 0: never fewer (docs/notebook.md, variant D).
    pub coarser_se: f64,
    /// Let EM move the latent mixture's means off the inducing points (eq. 8 holds them there).
    pub fit_means: bool,
    /// J's emission of a merged state.
    pub emission: Emission,
    /// The cost by which the latent mixture's components are merged into states.
    pub merge: Merge,
    /// The states of a one-column continuous stream.
    pub one_column: OneColumn,
}

/// The states of a one-column continuous stream (its latent space is a line).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OneColumn {
    /// K chosen as every other stream's (J, then the question).
    Chosen,
    /// Every mixture component a state, K = M — the intervals the GP's resolution draws along
    /// the line — for the model and the naive rules alike (docs/notebook.md, variant K1).
    Components,
    /// Every inducing point a state by ψ1 (the paper's rule), K = M; the naive rules' K = M
    /// (docs/notebook.md, variant P1).
    Inducing,
}

impl StatesOptions {
    /// The candidate K of a stream of `m` inducing points: those at most M, for the model's
    /// states and every naive rule's alike.
    pub fn candidates_within(&self, m: usize) -> Vec<usize> {
        self.candidates
            .iter()
            .copied()
            .filter(|&k| k <= m)
            .collect()
    }
}

impl Default for StatesOptions {
    fn default() -> Self {
        StatesOptions {
            rule: StateRule::Merged,
            automatic: true,
            candidates: vec![2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32],
            count: 8,
            sweeps: 2,
            refine: true,
            refine_folds: 1,
            coarser_se: 2.0,
            fit_means: true,
            emission: Emission::Auto,
            merge: Merge::Auto,
            one_column: OneColumn::Components,
        }
    }
}

/// How the network is learned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BnOptions {
    pub score: ScoreName,
    pub ess: f64,
    pub search: SearchName,
    pub max_parents: usize,
    pub evidence: EvidenceMode,
    pub parameter_ess: f64,
    /// Bootstrap resamples of the training rows the final structure's skeleton is drawn from
    /// (`selection::final_structure`); 0: the structure of all rows as found.
    pub bootstrap: usize,
}

impl Default for BnOptions {
    fn default() -> Self {
        BnOptions {
            score: ScoreName::Auto,
            ess: 10.0,
            search: SearchName::Auto,
            max_parents: 3,
            evidence: EvidenceMode::Hard,
            parameter_ess: 1.0,
            bootstrap: 0,
        }
    }
}

/// Choosing M per stream automatically from a sweep of fits at each candidate M.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AutoMOptions {
    pub enabled: bool,
    pub criterion: MCriterion,
    pub candidates: Vec<usize>,
    pub iters: usize,
    /// With `criterion = "used"`: the share of a candidate's inducing points that must be
    /// some training row's hard state.
    pub used_fraction: f64,
}

/// What the sweep of M reads to choose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MCriterion {
    /// The largest M whose inducing points are nearly all used as states (`used_fraction`).
    #[default]
    Used,
    /// The smallest M whose bound on held-out rows is within one standard error of the best
    /// candidate's (`pipeline::train`'s `held_out_m`): the resolution the stream's own rows
    /// support.
    HeldOut,
}

impl Default for AutoMOptions {
    fn default() -> Self {
        AutoMOptions {
            enabled: false,
            criterion: MCriterion::Used,
            candidates: vec![4, 6, 8, 10, 12, 16],
            iters: 300,
            used_fraction: 0.9,
        }
    }
}

/// What the evaluation reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvaluateOptions {
    /// The discrete stream classified (Table I); unset, the dataset's own question's
    /// (`streams.json`, [`crate::dataset::Question`]).
    pub target: Option<String>,
    /// Groups whose streams are the classification's evidence; unset, the dataset's question's.
    pub evidence_groups: Option<Vec<String>>,
    /// The continuous stream whose likelihood is mapped on the sphere (Fig. 2).
    pub position: String,
    /// k of the k-nearest-neighbour baseline.
    pub neighbours: usize,
    /// Latent samples per conditional mixture.
    pub samples: usize,
    /// Directions on the sphere (a Fibonacci lattice).
    pub sphere_points: usize,
    /// Put the paper's and two naive discretisations through the same search beside the
    /// model's (`pipeline::discretisers`).
    pub discretisers: bool,
    /// How an observed continuous stream enters the question (Table I's headline, the model's
    /// row of the discretisers table, `infer` given a vector): its hard state, its states'
    /// likelihoods (soft, virtual evidence), or what the run's validation fold favours.
    pub evidence: QuestionEvidence,
}

/// How an observed continuous stream enters the question ([`EvaluateOptions::evidence`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QuestionEvidence {
    /// The validation fold's choice: soft where Σ ln p(target | evidence) over the fold is
    /// larger with soft evidence than with hard (`PipelineModel::question_check`; variant E,
    /// docs/notebook.md).
    #[default]
    Auto,
    /// The state its q(x*) is assigned.
    Hard,
    /// Each state's likelihood (`StreamModel::state_likelihoods`).
    Soft,
}

impl EvaluateOptions {
    /// The question the run is evaluated on, as stream indices: the target, when it is a
    /// discrete stream of `specs`, and its evidence (every other stream of the evidence groups).
    pub fn question(&self, specs: &[StreamSpec]) -> Option<(usize, Vec<usize>)> {
        let name = self.target.as_deref()?;
        let groups = self.evidence_groups.as_deref().unwrap_or_default();
        let target = specs
            .iter()
            .position(|s| s.name == name && s.kind == StreamKind::Discrete)?;
        let evidence = (0..specs.len())
            .filter(|&s| s != target && groups.contains(&specs[s].group))
            .collect();
        Some((target, evidence))
    }

    /// The options with the target and evidence groups the configuration leaves unset taken
    /// from the dataset's own question (`streams.json`); evidence groups still unset are every
    /// group but the target's.
    pub fn for_data(&self, manifest: &Manifest) -> EvaluateOptions {
        let asked = manifest.question.as_ref();
        let target = self
            .target
            .clone()
            .or_else(|| asked.map(|q| q.target.clone()));
        let evidence_groups = self.evidence_groups.clone().or_else(|| {
            let target = target.as_deref()?;
            // The question's groups where it asks for this target, else all the others.
            Some(match asked.filter(|q| q.target == target) {
                Some(q) => q.evidence_groups.clone(),
                None => manifest.other_groups(target),
            })
        });
        EvaluateOptions {
            target,
            evidence_groups,
            ..self.clone()
        }
    }
}

impl Default for EvaluateOptions {
    fn default() -> Self {
        EvaluateOptions {
            target: None,
            evidence_groups: None,
            position: "upos".into(),
            neighbours: 5,
            samples: 400,
            sphere_points: 256,
            discretisers: true,
            evidence: QuestionEvidence::Auto,
        }
    }
}

/// A run's configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    pub seed: u64,
    pub gplvm: StreamOptions,
    pub streams: BTreeMap<String, StreamOverrides>,
    pub bn: BnOptions,
    pub auto_m: AutoMOptions,
    pub states: StatesOptions,
    pub evaluate: EvaluateOptions,
}

/// Why a configuration is not usable; one line naming the file or key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{0}")]
    Invalid(String),
}

impl PipelineConfig {
    /// Reads a TOML file (missing keys take their defaults).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::load_over(path, &PipelineConfig::default())
    }

    /// Reads a TOML file over `base` (a preset): the keys the file sets replace the base's,
    /// table by table; the others keep the base's values.
    pub fn load_over(path: &Path, base: &PipelineConfig) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            file: file.clone(),
            source,
        })?;
        // Parsed on its own first: its errors name the file's lines.
        let alone: PipelineConfig = toml::from_str(&text).map_err(|e| {
            let place = e
                .span()
                .map(|s| format!("line {}: ", text[..s.start].matches('\n').count() + 1))
                .unwrap_or_default();
            ConfigError::Parse {
                file: file.clone(),
                message: format!("{place}{}", e.message()),
            }
        })?;
        let config = if *base == PipelineConfig::default() {
            alone
        } else {
            let table: toml::Table = toml::from_str(&text).expect("parsed above");
            let mut merged = toml::Value::try_from(base).expect("a configuration serialises");
            overlay(&mut merged, toml::Value::Table(table));
            merged
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Parse {
                    file: file.clone(),
                    message: e.message().to_string(),
                })?
        };
        config.validate().map_err(|e| ConfigError::Parse {
            file,
            message: e.to_string(),
        })?;
        Ok(config)
    }

    /// The options of stream `name` of `columns` columns: the defaults (a wide stream's, when
    /// it has at least `wide_columns`) with its overrides applied.
    pub fn stream(&self, name: &str, columns: usize) -> StreamOptions {
        let mut o = self.gplvm.clone();
        if o.wide_columns > 0 && columns >= o.wide_columns {
            if let Latent::Fixed(_) = o.latent {
                o.latent = Latent::Fixed(o.wide_latent);
            }
            o.inducing = o.wide_inducing;
        }
        if let Some(v) = self.streams.get(name) {
            o.latent = v.latent.unwrap_or(o.latent);
            o.latent_max = v.latent_max.unwrap_or(o.latent_max);
            o.inducing = v.inducing.unwrap_or(o.inducing);
            o.iters = v.iters.unwrap_or(o.iters);
            o.prior = v.prior.unwrap_or(o.prior);
            o.prior_beta = v.prior_beta.unwrap_or(o.prior_beta);
            o.prior_width = v.prior_width.unwrap_or(o.prior_width);
            o.compare_without_prior = v.compare_without_prior.unwrap_or(o.compare_without_prior);
            o.fit_rows = v.fit_rows.unwrap_or(o.fit_rows);
        }
        o
    }

    /// Stream `name`'s overrides, created empty when it has none (the explorer's streams panel
    /// edits them).
    pub fn stream_overrides_mut(&mut self, name: &str) -> &mut StreamOverrides {
        self.streams.entry(name.to_string()).or_default()
    }

    /// The paper's configuration (`--preset paper`): one state per inducing point assigned by
    /// ψ1, a fixed M = 10 and Q = 2 for every stream, hard evidence, BIC.
    pub fn paper() -> Self {
        let mut c = PipelineConfig::default();
        // Two latent dimensions, the paper's Fig. 1, and its M for every stream.
        c.gplvm.latent = Latent::Fixed(2);
        c.gplvm.inducing = 10;
        c.gplvm.wide_columns = 0;
        c.states.rule = StateRule::Inducing;
        c.states.automatic = false;
        c.states.fit_means = false;
        c.auto_m.enabled = false;
        c.bn.evidence = EvidenceMode::Hard;
        c.bn.score = ScoreName::Bic;
        c.evaluate.evidence = QuestionEvidence::Hard;
        c
    }

    /// Stream `name`'s fixed number of states, if its overrides set one.
    pub fn states_fixed(&self, name: &str) -> Option<usize> {
        self.streams.get(name).and_then(|o| o.states)
    }

    /// The fixed K of stream `name` of `columns` columns and `m` inducing points: its
    /// overrides', else M for a one-column stream under `one_column = "components"` or
    /// `"inducing"`.
    pub fn k_fixed(&self, name: &str, columns: usize, m: usize) -> Option<usize> {
        self.states_fixed(name)
            .or((self.states.one_column != OneColumn::Chosen && columns == 1).then_some(m))
    }

    /// Whether stream `name` of `columns` columns has the paper's states, one per inducing
    /// point by ψ1: under `rule = "inducing"`, and for a one-column stream under the merged
    /// rule with `one_column = "inducing"` and no K of its own.
    pub fn psi1_states(&self, name: &str, columns: usize) -> bool {
        match self.states.rule {
            StateRule::Inducing => true,
            StateRule::Merged => {
                self.states.one_column == OneColumn::Inducing
                    && columns == 1
                    && self.states_fixed(name).is_none()
            }
            StateRule::Quantile | StateRule::Kmeans => false,
        }
    }

    /// Whether M was set for this stream explicitly (then automatic M leaves it alone).
    pub fn inducing_fixed(&self, name: &str) -> bool {
        self.streams.get(name).is_some_and(|o| o.inducing.is_some())
    }

    /// Checks value ranges; the message names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: String| Err(ConfigError::Invalid(m));
        let mut all = vec![("gplvm".to_string(), self.gplvm.clone())];
        all.extend(
            self.streams
                .keys()
                .map(|k| (format!("streams.{k}"), self.stream(k, 0))),
        );
        let g = &self.gplvm;
        if g.wide_columns > 0 {
            if g.wide_latent < 1 {
                return bad("gplvm.wide_latent must be at least 1".into());
            }
            if g.wide_inducing < 2 {
                return bad("gplvm.wide_inducing must be at least 2".into());
            }
            if g.fit_rows < g.wide_inducing {
                return bad(format!(
                    "gplvm.fit_rows must be at least wide_inducing ({}), or wide streams off \
                     (wide_columns = 0)",
                    g.wide_inducing
                ));
            }
        }
        for (key, o) in all {
            if o.latent == Latent::Fixed(0) {
                return bad(format!("{key}.latent must be at least 1"));
            }
            if o.latent_max < 2 {
                return bad(format!("{key}.latent_max must be at least 2"));
            }
            if o.inducing < 2 {
                return bad(format!("{key}.inducing must be at least 2"));
            }
            if o.fit_rows < o.inducing {
                return bad(format!(
                    "{key}.fit_rows must be at least its inducing points ({})",
                    o.inducing
                ));
            }
            if !(o.prior_beta.is_finite() && o.prior_beta >= 0.0) {
                return bad(format!("{key}.prior_beta must be a finite number >= 0"));
            }
            if !(o.prior_width.is_finite() && o.prior_width > 0.0) {
                return bad(format!("{key}.prior_width must be a finite number > 0"));
            }
        }
        if !(self.bn.ess.is_finite() && self.bn.ess > 0.0) {
            return bad("bn.ess must be > 0".into());
        }
        if !(self.bn.parameter_ess.is_finite() && self.bn.parameter_ess > 0.0) {
            return bad("bn.parameter_ess must be > 0 (it keeps unseen states possible)".into());
        }
        if self.auto_m.enabled && self.auto_m.candidates.iter().any(|&m| m < 2) {
            return bad("auto_m.candidates must all be at least 2".into());
        }
        if self.auto_m.enabled && self.auto_m.candidates.is_empty() {
            return bad("auto_m.candidates is empty".into());
        }
        let st = &self.states;
        if st.count < 1 || st.candidates.iter().any(|&k| k < 1) {
            return bad("states.count and states.candidates must be at least 1".into());
        }
        if !(1..=5).contains(&st.refine_folds) {
            return bad("states.refine_folds must be 1 to 5 (folds of five)".into());
        }
        if !(st.coarser_se.is_finite() && st.coarser_se >= 0.0) {
            return bad("states.coarser_se must be a finite number >= 0".into());
        }
        if st.automatic && st.rule.has_k() && st.candidates.is_empty() {
            return bad("states.candidates is empty".into());
        }
        if let Some((name, _)) = self
            .streams
            .iter()
            .find(|(_, o)| o.states.is_some_and(|k| k < 1))
        {
            return bad(format!("streams.{name}.states must be at least 1"));
        }
        if !(0.0..=1.0).contains(&self.auto_m.used_fraction) {
            return bad("auto_m.used_fraction must be in [0, 1]".into());
        }
        let e = &self.evaluate;
        if e.neighbours == 0 || e.samples == 0 || e.sphere_points < 4 {
            return bad("evaluate: neighbours and samples must be >= 1, sphere_points >= 4".into());
        }
        Ok(())
    }
}

/// `top`'s keys written over `base`, tables merged key by key.
fn overlay(base: &mut toml::Value, top: toml::Value) {
    match (base, top) {
        (toml::Value::Table(b), toml::Value::Table(t)) => {
            for (k, v) in t {
                match b.get_mut(&k) {
                    Some(slot) => overlay(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Loads `text` from a file of its own (the errors name a file), removed afterwards.
    fn parse(text: &str) -> Result<PipelineConfig, String> {
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("latentbn-config-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.toml");
        std::fs::write(&path, text).unwrap();
        let r = PipelineConfig::load(&path).map_err(|e| e.to_string());
        std::fs::remove_dir_all(&dir).unwrap();
        r
    }

    #[test]
    fn defaults_overrides_and_errors() {
        let c = parse("seed = 3\n[gplvm]\ninducing = 12\n[streams.fcfg]\nlatent = 3\n").unwrap();
        assert_eq!(c.seed, 3);
        assert_eq!(c.stream("upos", 3).inducing, 12);
        assert_eq!(
            (c.stream("fcfg", 3).latent, c.stream("fcfg", 3).inducing),
            (Latent::Fixed(3), 12)
        );
        assert!(!c.inducing_fixed("fcfg"));
        assert_eq!(c.bn, BnOptions::default());
        let c = parse("[bn]\nscore = \"bdeu-tree\"\ness = 5.0\n").unwrap();
        assert_eq!((c.bn.score, c.bn.ess), (ScoreName::BdeuTree, 5.0));

        assert_eq!(
            (c.stream("upos", 3).latent, c.stream("upos", 3).latent_max),
            (Latent::Fixed(2), 4)
        );
        let c = parse("[gplvm]\nlatent = 3\n[streams.dir]\nlatent = \"auto\"\nlatent_max = 6\n")
            .unwrap();
        assert_eq!(
            (c.stream("upos", 3).latent, c.stream("dir", 3).latent),
            (Latent::Fixed(3), Latent::Auto)
        );
        assert_eq!(c.stream("dir", 3).latent_max, 6);
        assert_eq!(
            (Latent::Fixed(3).fixed(2), Latent::Auto.fixed(2)),
            (Some(2), None)
        );
        let e = parse("[gplvm]\nlatent_max = 1\n").unwrap_err();
        assert!(e.contains("gplvm.latent_max must be at least 2"), "{e}");
        let e = parse("[gplvm]\nlatent = -1\n").unwrap_err();
        assert!(
            e.contains("line 2") && e.contains("latent must be \"auto\" or a whole number"),
            "{e}"
        );
        let e = parse("[gplvm]\ninducing = \"many\"\n").unwrap_err();
        assert!(e.contains(".toml: line 2: invalid type"), "{e}");
        let e = parse("[bn]\nsearch = \"greedy\"\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("unknown variant"), "{e}");
        let e = parse("[gplvm]\nlatnet = 2\n").unwrap_err();
        assert!(e.contains("unknown field `latnet`"), "{e}");
        let e = parse("[streams.upos]\ninducing = 1\n").unwrap_err();
        assert!(
            e.contains("streams.upos.inducing must be at least 2"),
            "{e}"
        );
        assert!(!e.contains('\n'));
        let e = parse("[streams.upos]\nfit_rows = 12\n").unwrap_err();
        assert!(
            e.contains("streams.upos.fit_rows must be at least its inducing points (16)"),
            "{e}"
        );
        let c = parse("[gplvm]\nfit_rows = 500\n[streams.dir]\nfit_rows = 900\n").unwrap();
        assert_eq!(
            (c.stream("upos", 3).fit_rows, c.stream("dir", 3).fit_rows),
            (500, 900)
        );

        // The network's states: per-stream K, the rule, and their errors.
        let c = parse("[streams.upos]\nstates = 5\n[states]\nrule = \"inducing\"\n").unwrap();
        assert_eq!(
            (c.states_fixed("upos"), c.states_fixed("dir")),
            (Some(5), None)
        );
        assert_eq!(c.states.rule, StateRule::Inducing);
        let e = parse("[states]\ncount = 0\n").unwrap_err();
        assert!(
            e.contains("states.count and states.candidates must be at least 1"),
            "{e}"
        );
        let e = parse("[streams.dir]\nstates = 0\n").unwrap_err();
        assert!(e.contains("streams.dir.states must be at least 1"), "{e}");
        let c = parse("[states]\nrule = \"kmeans\"\n").unwrap();
        assert_eq!(c.states.rule.naive(), Some(NaiveRule::Kmeans));
        let c = parse("[states]\nrule = \"quantile\"\n").unwrap();
        assert_eq!(c.states.rule.naive(), Some(NaiveRule::Quantile));
        assert!(c.states.rule.has_k() && !StateRule::Inducing.has_k());
        assert_eq!(StateRule::Merged.naive(), None);
        let e = parse("[states]\nrule = \"voronoi\"\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("unknown variant"), "{e}");
        let p = PipelineConfig::paper();
        assert_eq!(
            (p.states.rule, p.gplvm.inducing, p.bn.score),
            (StateRule::Inducing, 10, ScoreName::Bic)
        );
        // The paper fits every stream alike, however wide.
        assert_eq!(
            (p.stream("pix", 240).latent, p.stream("pix", 240).inducing),
            (Latent::Fixed(2), 10)
        );
    }

    /// `states.one_column`: "components" fixes a one-column stream's K at its M (an override
    /// still wins), "chosen" leaves it to the choice; wider streams are never fixed by it.
    #[test]
    fn a_one_column_stream_keeps_its_components_or_has_its_k_chosen() {
        let c =
            parse("[states]\none_column = \"components\"\n[streams.praf]\nstates = 5\n").unwrap();
        assert_eq!(
            (
                c.k_fixed("pmek", 1, 16),
                c.k_fixed("praf", 1, 16),
                c.k_fixed("upos", 3, 16)
            ),
            (Some(16), Some(5), None)
        );
        let c = parse("[states]\none_column = \"chosen\"\n").unwrap();
        assert_eq!(c.k_fixed("pmek", 1, 16), None);
        assert!(!c.psi1_states("pmek", 1));
        // "inducing": the paper's states for a one-column stream without a K of its own.
        let c = parse("[states]\none_column = \"inducing\"\n[streams.praf]\nstates = 5\n").unwrap();
        assert_eq!(c.k_fixed("pmek", 1, 16), Some(16));
        assert!(c.psi1_states("pmek", 1) && !c.psi1_states("praf", 1));
        assert!(!c.psi1_states("upos", 3));
        let e = parse("[states]\none_column = \"all\"\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("unknown variant"), "{e}");
    }

    /// The M sweep's criterion: states used by default, "held-out" by name, nothing else.
    #[test]
    fn the_m_sweep_reads_states_used_or_the_held_out_bound() {
        assert_eq!(PipelineConfig::default().auto_m.criterion, MCriterion::Used);
        let held = parse("[auto_m]\nenabled = true\ncriterion = \"held-out\"\n").unwrap();
        assert_eq!(held.auto_m.criterion, MCriterion::HeldOut);
        let e = parse("[auto_m]\ncriterion = \"best\"\n").unwrap_err();
        assert!(e.contains("unknown variant"), "{e}");
    }

    /// A wide stream (at least `wide_columns` columns, 32 by default) gets the wide Q and M; its
    /// own overrides still win and "auto" keeps ARD's choice; 0 and the paper preset turn it off.
    #[test]
    fn wide_streams_get_more_latent_dimensions_and_inducing_points() {
        let q_m = |c: &PipelineConfig, name: &str, d: usize| {
            let o = c.stream(name, d);
            (o.latent, o.inducing)
        };
        assert_eq!(
            q_m(&PipelineConfig::default(), "pix", 240),
            (Latent::Fixed(4), 32)
        );
        assert_eq!(
            q_m(&PipelineConfig::paper(), "pix", 240),
            (Latent::Fixed(2), 10)
        );
        let off = parse("[gplvm]\nwide_columns = 0\n").unwrap();
        assert_eq!(q_m(&off, "pix", 240), (Latent::Fixed(2), 16));
        let c = parse("[gplvm]\nwide_columns = 32\n").unwrap();
        assert_eq!(q_m(&c, "dir", 31), (Latent::Fixed(2), 16));
        assert_eq!(q_m(&c, "pix", 32), (Latent::Fixed(4), 32));
        let wide = "[gplvm]\nwide_columns = 32\n";
        let c = parse(&format!(
            "{wide}[streams.pix]\ninducing = 20\n[streams.fac]\nlatent = 3\n"
        ))
        .unwrap();
        assert_eq!(q_m(&c, "pix", 240), (Latent::Fixed(4), 20));
        assert_eq!(q_m(&c, "fac", 216), (Latent::Fixed(3), 32));
        let c = parse(&format!("{wide}latent = \"auto\"\nwide_inducing = 24\n")).unwrap();
        assert_eq!(q_m(&c, "pix", 240), (Latent::Auto, 24));
        let e = parse(&format!("{wide}wide_latent = 0\n")).unwrap_err();
        assert!(e.contains("gplvm.wide_latent must be at least 1"), "{e}");
        let e = parse(&format!("{wide}fit_rows = 20\n")).unwrap_err();
        assert!(
            e.contains("gplvm.fit_rows must be at least wide_inducing (32)"),
            "{e}"
        );
        assert!(parse("[gplvm]\nfit_rows = 20\nwide_columns = 0\n").is_ok());
    }

    /// A file over a preset: its keys win, the preset keeps the rest, and its errors still
    /// name the file's line.
    #[test]
    fn a_file_composes_with_a_preset() {
        let dir = std::env::temp_dir().join(format!("latentbn-over-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("over.toml");
        std::fs::write(
            &path,
            "[evaluate]\ntarget = \"digit\"\n[gplvm]\nlatent = 3\n",
        )
        .unwrap();
        let c = PipelineConfig::load_over(&path, &PipelineConfig::paper()).unwrap();
        assert_eq!(c.evaluate.target.as_deref(), Some("digit"));
        assert_eq!((c.gplvm.latent, c.gplvm.inducing), (Latent::Fixed(3), 10));
        assert_eq!(
            (c.states.rule, c.states.automatic, c.bn.score),
            (StateRule::Inducing, false, ScoreName::Bic)
        );
        let plain = PipelineConfig::load(&path).unwrap();
        assert_eq!(
            (plain.gplvm.inducing, plain.states.rule),
            (16, StateRule::Merged)
        );
        std::fs::write(&path, "[gplvm]\nlatent = \"two\"\n").unwrap();
        let e = PipelineConfig::load_over(&path, &PipelineConfig::paper()).unwrap_err();
        assert!(e.to_string().contains("over.toml: line 2"), "{e}");
        assert!(
            e.to_string()
                .contains("latent must be \"auto\" or a whole number, not \"two\""),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The question: the file's, else the dataset's, and evidence groups default to every
    /// group but the target's.
    #[test]
    fn the_question_comes_from_the_data_unless_configured() {
        use crate::dataset::{Question, Split, StreamKind};
        let spec = |name: &str, group: &str, kind| StreamSpec {
            name: name.into(),
            group: group.into(),
            kind,
            columns: vec![name.into()],
            states: if kind == StreamKind::Discrete {
                vec!["a".into(), "b".into()]
            } else {
                vec![]
            },
            description: String::new(),
        };
        let mut m = Manifest {
            format: crate::dataset::FORMAT.into(),
            version: crate::dataset::VERSION,
            csv: "d.csv".into(),
            streams: vec![
                spec("x", "V", StreamKind::Continuous),
                spec("y", "W", StreamKind::Continuous),
                spec("label", "T", StreamKind::Discrete),
                spec("other", "T", StreamKind::Discrete),
            ],
            objects: vec![],
            object_column: None,
            split: Split {
                seed: 0,
                test_fraction: 0.0,
                test: vec![],
                draw: false,
            },
            structure: vec![],
            question: Some(Question {
                target: "label".into(),
                evidence_groups: vec!["V".into()],
            }),
            ceiling: None,
            truth: None,
            notes: String::new(),
        };
        let e = EvaluateOptions::default();
        assert_eq!(e.question(&m.streams), None);
        let r = e.for_data(&m);
        assert_eq!(r.question(&m.streams), Some((2, vec![0])));
        let own = EvaluateOptions {
            target: Some("other".into()),
            ..EvaluateOptions::default()
        };
        // Another target than the data's: every group but its own.
        assert_eq!(own.for_data(&m).question(&m.streams), Some((3, vec![0, 1])));
        m.question = None;
        assert_eq!(e.for_data(&m).question(&m.streams), None);
    }
}
