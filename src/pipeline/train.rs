//! Training: each continuous stream's GP-LVM (with automatic Q, and M when asked), the latent
//! mixtures, then the network's structure and parameters over all streams.

use super::config::{EvidenceMode, MCriterion, PipelineConfig, ScoreName, StreamOptions};
use super::discrete::{discretise, rows_of, soft_as_likelihoods, soft_evidence};
use super::error::TrainError;
use super::model::{
    AutoMCurve, AutoMPoint, LatentChoice, LearnedNetwork, MergedStates, NaiveStates, Pipeline,
    PipelineModel, QuestionCheck, SeparationStats, StatesCurve, StreamModel, TargetCurve,
    observed_latent,
};
use super::selection::{
    HeldOut, argmax, exact_search_for, final_structure, held_out_conditional,
    learn_structure_shared, score_candidates,
};
use super::state_count::{Level, StreamLevels, choose, refine};
use crate::bn::DiscreteData;
use crate::bn::estimate::{Estimator, Rows, fit_parameters_em, fit_parameters_with};
use crate::bn::score::Score;
use crate::bn::search::Shared;
use crate::dataset::{Dataset, StreamKind};
use crate::gplvm::model::{TrainOptions, fit_subset, rows_of as matrix_rows};
use crate::gplvm::{GplvmModel, Params, Progress, SeparationPrior, ard};
use crate::grouping::Hierarchy;
use crate::mixture::{Mixture, MixtureOptions};
use crate::naive::NaiveBins;
use faer::Mat;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;
use std::cell::OnceCell;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

/// What training reports as it goes.
#[derive(Clone, Debug)]
pub enum Event<'a> {
    /// A stage started: `streams`, `network`.
    Stage(&'a str),
    /// One optimiser step of a stream's final GP-LVM fit, with the parameters reached (the
    /// explorer draws the latent space moving from them).
    Iteration {
        stream: &'a str,
        iter: usize,
        max: usize,
        elbo: f64,
        params: &'a Params,
    },
    /// The automatic choice of M starts fitting candidate `m` (the `index`-th of `of`).
    Candidate {
        stream: &'a str,
        m: usize,
        index: usize,
        of: usize,
    },
    /// A stream's GP-LVM is done.
    StreamDone {
        stream: &'a str,
        done: usize,
        total: usize,
    },
}

/// Trains the pipeline on the dataset's training split.
pub fn train(
    data: &Dataset,
    config: &PipelineConfig,
    events: &(dyn Fn(Event<'_>) -> ControlFlow<()> + Sync),
) -> Result<PipelineModel, TrainError> {
    let run = Session::start(data, config, events)?;
    let specs = &data.manifest.streams;
    let continuous: Vec<usize> = (0..specs.len())
        .filter(|&s| specs[s].kind == StreamKind::Continuous)
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let trained: Vec<Result<(usize, StreamModel), TrainError>> = continuous
        .par_iter()
        .map(|&s| {
            let m = run.stream(s)?;
            let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
            run.check(events(Event::StreamDone {
                stream: &specs[s].name,
                done: finished,
                total: continuous.len(),
            }));
            Ok((s, m))
        })
        .collect();
    run.cancelled()?;
    let mut models: Vec<Option<StreamModel>> = (0..specs.len()).map(|_| None).collect();
    for r in trained {
        let (s, m) = r?;
        models[s] = Some(m);
    }
    run.network(models, None)
}

/// How [`retrain_stream`] fits the stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refit {
    /// From the start, as [`train`] fits it (its automatic Q and M, PCA initialisation, the
    /// configured iterations, the comparison fit without the prior): the stream's GP-LVM is
    /// the one a fresh run of that configuration trains.
    Fresh,
    /// Warm from the stream's current fit ([`GplvmModel::train_warm`]: its inducing points
    /// kept, added or removed, its rows' latent means, its kernel), stopping when the bound
    /// stops moving ([`crate::gplvm::model::WARM_STOP`]) — what the explorer's retrain does
    /// after M or the prior moved. Q stays the stream's current Q unless the configuration
    /// fixes another (then the fit is fresh); the comparison without the prior is not fitted
    /// (`None`) and [`complete_stream`] adds it afterwards.
    Warm,
}

/// Retrains one continuous stream of a trained model with the stream's options in `config`
/// (the other streams keep their GP-LVMs and their states), chooses its number of states, then
/// learns the network over all streams again — what the explorer's "retrain stream" does after
/// M, Q or the prior changed.
pub fn retrain_stream(
    data: &Dataset,
    config: &PipelineConfig,
    previous: &PipelineModel,
    stream: &str,
    refit: Refit,
    events: &(dyn Fn(Event<'_>) -> ControlFlow<()> + Sync),
) -> Result<PipelineModel, TrainError> {
    let s = retrained_stream(data, previous, stream)?;
    let run = Session::start(data, config, events)?;
    let spec = &data.manifest.streams[s];
    let before = previous.config.stream(&spec.name, spec.columns.len());
    let model = match (refit, previous.models[s].as_ref()) {
        (Refit::Warm, Some(from)) => run.stream_from(s, from, &before)?,
        _ => run.stream(s)?,
    };
    run.check(events(Event::StreamDone {
        stream,
        done: 1,
        total: 1,
    }));
    run.cancelled()?;
    let mut models = previous.models.clone();
    models[s] = Some(model);
    run.network(models, Some((previous.pipeline, s)))
}

/// Adds what a warm [`retrain_stream`] leaves out of `stream`: its comparison fit without the
/// separation prior (Fig. 1's right-hand panel), as a fresh run fits it, when the stream's
/// options ask for one. The states and the network do not depend on it.
pub fn complete_stream(
    data: &Dataset,
    config: &PipelineConfig,
    model: &mut PipelineModel,
    stream: &str,
    events: &(dyn Fn(Event<'_>) -> ControlFlow<()> + Sync),
) -> Result<(), TrainError> {
    let s = retrained_stream(data, model, stream)?;
    let run = Session::start(data, config, events)?;
    let m = model.models[s].as_mut().ok_or(TrainError::Mismatch)?;
    if m.without_prior_model.is_none() {
        let y = rows_of(data, s, &run.rows);
        m.without_prior_model = run.without_prior(s, &y, &m.gplvm.options)?;
        m.without_prior =
            (m.without_prior_model.as_ref()).map(|g| SeparationStats::of(g, &g.assign_training()));
    }
    Ok(())
}

/// The index of continuous `stream` of `model`, whose streams must be the data's.
fn retrained_stream(
    data: &Dataset,
    model: &PipelineModel,
    stream: &str,
) -> Result<usize, TrainError> {
    let specs = &data.manifest.streams;
    if model.streams.len() != specs.len()
        || model
            .streams
            .iter()
            .zip(specs)
            .any(|(a, b)| a.name != b.name || a.kind != b.kind)
    {
        return Err(TrainError::Mismatch);
    }
    specs
        .iter()
        .position(|x| x.name == stream && x.kind == StreamKind::Continuous)
        .ok_or_else(|| TrainError::UnknownStream(stream.into()))
}

/// One training job: the data, the configuration, where events go and whether it was
/// cancelled (any event answered with `Break`, from any thread).
struct Session<'a> {
    data: &'a Dataset,
    /// The run's configuration, its question resolved against the data's
    /// ([`super::config::EvaluateOptions::for_data`]): what the model keeps.
    config: PipelineConfig,
    events: &'a (dyn Fn(Event<'_>) -> ControlFlow<()> + Sync),
    rows: Vec<usize>,
    cancelled: AtomicBool,
}

impl<'a> Session<'a> {
    /// Checks the configuration against the data and reports the `streams` stage.
    fn start(
        data: &'a Dataset,
        config: &'a PipelineConfig,
        events: &'a (dyn Fn(Event<'_>) -> ControlFlow<()> + Sync),
    ) -> Result<Session<'a>, TrainError> {
        let specs = &data.manifest.streams;
        for name in config.streams.keys() {
            if !specs
                .iter()
                .any(|s| &s.name == name && s.kind == StreamKind::Continuous)
            {
                return Err(TrainError::UnknownOverride(name.clone()));
            }
        }
        // The configuration's own check knows no stream's width; here a wide stream's M
        // (`wide_inducing`) meets its fit_rows before any fit.
        for spec in specs.iter().filter(|s| s.kind == StreamKind::Continuous) {
            let o = config.stream(&spec.name, spec.columns.len());
            if o.fit_rows < o.inducing {
                return Err(TrainError::FitRows {
                    stream: spec.name.clone(),
                    columns: spec.columns.len(),
                    fit_rows: o.fit_rows,
                    inducing: o.inducing,
                });
            }
        }
        let rows = data.train_rows();
        if rows.is_empty() {
            return Err(TrainError::NoTrainingRows);
        }
        let e = &config.evaluate;
        if let Some(t) = e.target.as_deref().filter(|t| {
            !specs
                .iter()
                .any(|s| &s.name == t && s.kind == StreamKind::Discrete)
        }) {
            return Err(TrainError::UnknownTarget(t.into()));
        }
        if let Some(g) =
            (e.evidence_groups.iter().flatten()).find(|g| !specs.iter().any(|s| &s.group == *g))
        {
            return Err(TrainError::UnknownGroup(g.clone()));
        }
        let session = Session {
            data,
            config: PipelineConfig {
                evaluate: config.evaluate.for_data(&data.manifest),
                ..config.clone()
            },
            events,
            rows,
            cancelled: AtomicBool::new(false),
        };
        if !session.check(events(Event::Stage("streams"))) {
            return Err(TrainError::Cancelled);
        }
        Ok(session)
    }

    /// Records a `Break` answer; whether to go on.
    fn check(&self, flow: ControlFlow<()>) -> bool {
        if flow.is_break() {
            self.cancelled.store(true, Ordering::Relaxed);
        }
        !self.cancelled.load(Ordering::Relaxed)
    }

    fn cancelled(&self) -> Result<(), TrainError> {
        if self.cancelled.load(Ordering::Relaxed) {
            Err(TrainError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// Stream `s`'s GP-LVM (after the automatic choices of Q, and of M when asked), its
    /// comparison fit without the prior and its latent mixture.
    fn stream(&self, s: usize) -> Result<StreamModel, TrainError> {
        let config = &self.config;
        let spec = &self.data.manifest.streams[s];
        let name = spec.name.as_str();
        let y = rows_of(self.data, s, &self.rows);
        let seed = config.seed.wrapping_add(s as u64);
        let mut opts = config.stream(name, spec.columns.len());
        let (q, latent_choice) = self.choose_latent(&opts, name, &spec.columns, &y, seed)?;
        let auto_m = if config.auto_m.enabled && !config.inducing_fixed(name) {
            let curve = self.choose_m(&opts, q, name, &spec.columns, &y, seed)?;
            opts.inducing = curve.chosen;
            Some(curve)
        } else {
            None
        };
        let train_opts = train_options(&opts, q, opts.prior, seed, opts.iters);
        let gplvm = fit_stream(name, &spec.columns, &y, &train_opts, &|p| {
            self.iteration(s, opts.iters, p)
        })?;
        let without_prior_model = self.without_prior(s, &y, &gplvm.options)?;
        self.finish(s, &y, gplvm, without_prior_model, auto_m, latent_choice)
    }

    /// Stream `s` fitted warm from `from`, its current model fitted with options `before`
    /// ([`Refit::Warm`]); a fresh fit ([`Self::stream`]) where the configuration asks for what
    /// a warm start cannot give: another rule for Q than `before`'s (Q is kept, with how it
    /// was chosen), or the automatic choice of M.
    fn stream_from(
        &self,
        s: usize,
        from: &StreamModel,
        before: &StreamOptions,
    ) -> Result<StreamModel, TrainError> {
        let config = &self.config;
        let spec = &self.data.manifest.streams[s];
        let name = spec.name.as_str();
        let opts = config.stream(name, spec.columns.len());
        let q = from.gplvm.params.q();
        let other_q = (opts.latent, opts.latent_max) != (before.latent, before.latent_max);
        let auto_m = config.auto_m.enabled && !config.inducing_fixed(name);
        if other_q || auto_m || from.gplvm.y.nrows() != self.rows.len() {
            return self.stream(s);
        }
        let seed = config.seed.wrapping_add(s as u64);
        let train_opts = train_options(&opts, q, opts.prior, seed, opts.iters);
        let gplvm = (from.gplvm)
            .train_warm(&train_opts, crate::gplvm::model::WARM_STOP, |p| {
                if self.iteration(s, opts.iters, p) {
                    ControlFlow::Continue(())
                } else {
                    ControlFlow::Break(())
                }
            })
            .map_err(|source| TrainError::Gplvm {
                stream: name.into(),
                source,
            })?;
        let y = rows_of(self.data, s, &self.rows);
        self.finish(s, &y, gplvm, None, None, from.latent_choice.clone())
    }

    /// Reports one optimiser step of stream `s`'s fit of at most `max` steps; whether to go
    /// on.
    fn iteration(&self, s: usize, max: usize, p: &Progress<'_>) -> bool {
        let name = &self.data.manifest.streams[s].name;
        self.check((self.events)(Event::Iteration {
            stream: name,
            iter: p.iter,
            max,
            elbo: p.elbo,
            params: p.params,
        }))
    }

    /// Stream `s`'s comparison fit without the separation prior (Fig. 1's right-hand panel)
    /// to its training rows `y`, for its fit of `with`, when its options ask for one and that
    /// fit has the prior.
    fn without_prior(
        &self,
        s: usize,
        y: &Mat<f64>,
        with: &crate::gplvm::model::TrainOptions,
    ) -> Result<Option<GplvmModel>, TrainError> {
        let spec = &self.data.manifest.streams[s];
        let opts = self.config.stream(&spec.name, spec.columns.len());
        if !(opts.compare_without_prior && with.prior.is_some()) {
            return Ok(None);
        }
        let plain = crate::gplvm::model::TrainOptions {
            prior: None,
            ..with.clone()
        };
        fit_stream(&spec.name, &spec.columns, y, &plain, &|_| {
            self.check(ControlFlow::Continue(()))
        })
        .map(Some)
    }

    /// Stream `s`'s model around its GP-LVM fitted to its training rows `y`: the separation
    /// figures, the latent mixture and the states' rule.
    fn finish(
        &self,
        s: usize,
        y: &Mat<f64>,
        gplvm: GplvmModel,
        without_prior_model: Option<GplvmModel>,
        auto_m: Option<AutoMCurve>,
        latent_choice: Option<LatentChoice>,
    ) -> Result<StreamModel, TrainError> {
        let config = &self.config;
        let spec = &self.data.manifest.streams[s];
        let name = spec.name.as_str();
        let seed = config.seed.wrapping_add(s as u64);
        let assignment = gplvm.assign_training();
        let with_prior = SeparationStats::of(&gplvm, &assignment);
        let without_prior = without_prior_model
            .as_ref()
            .map(|m| SeparationStats::of(m, &m.assign_training()));
        let mixture_error = |source| TrainError::Mixture {
            stream: name.into(),
            source,
        };
        // The states' K until the choice (if any): the stream's fixed K, else `states.count`.
        let k = config
            .k_fixed(name, spec.columns.len(), gplvm.params.m())
            .unwrap_or(config.states.count)
            .clamp(1, gplvm.params.m());
        let (mixture, states, naive) = match config.states.rule.naive() {
            Some(rule) => {
                let bins = NaiveBins::fit(rule, gplvm.y.as_ref(), k, seed);
                let (naive, mixture) =
                    NaiveStates::fit(bins, gplvm.y.as_ref(), gplvm.params.x_mean.as_ref())
                        .map_err(mixture_error)?;
                (mixture, None, Some(naive))
            }
            None => {
                let (_, seen_means) = observed_latent(y.as_ref(), gplvm.params.x_mean.as_ref());
                let mixture = Mixture::fit(
                    seen_means.as_ref(),
                    gplvm.params.z.as_ref(),
                    &MixtureOptions {
                        fit_means: config.states.fit_means,
                        ..MixtureOptions::default()
                    },
                )
                .map_err(mixture_error)?;
                let merged = !config.psi1_states(name, spec.columns.len());
                let states = merged.then(|| MergedStates {
                    hierarchy: Hierarchy::of_mixture(&mixture, config.states.merge),
                    k,
                    curve: None,
                    target_curve: None,
                });
                (mixture, states, None)
            }
        };
        self.cancelled()?;
        Ok(StreamModel {
            gplvm,
            mixture,
            with_prior,
            without_prior,
            without_prior_model,
            auto_m,
            latent_choice,
            states,
            naive,
        })
    }

    /// The stream's latent dimension Q, never more than its columns (Q ≤ D: a one-column
    /// stream's states are cuts of a line, not of a plane it cannot fill). `latent = "auto"`
    /// on a stream of more than two columns first fits Q = min(D, `latent_max`) on at most
    /// [`EXPLORE_ROWS`] of its rows (same seed, prior and iterations, nothing placed) and
    /// takes the dimensions its ARD keeps, at least two ([`ard`]): a wide view gets the
    /// dimensions it uses, while a stream whose clusters live in two keeps two — extra
    /// dimensions that ARD switches off still hold the rows spread as the prior's N(0, 1),
    /// along which the latent mixture would split clusters.
    fn choose_latent(
        &self,
        opts: &StreamOptions,
        name: &str,
        columns: &[String],
        y: &Mat<f64>,
        seed: u64,
    ) -> Result<(usize, Option<LatentChoice>), TrainError> {
        let d = columns.len();
        if let Some(q) = opts.latent.fixed(d) {
            return Ok((q, None));
        }
        let explored = d.min(opts.latent_max);
        if explored <= 2 {
            return Ok((explored, None));
        }
        let n = y.nrows();
        let take = n
            .min(opts.fit_rows)
            .min(EXPLORE_ROWS)
            .max(opts.inducing.min(n));
        let rows = explore_rows(y, take, seed);
        let sample = matrix_rows(y.as_ref(), &rows);
        let mut train_opts = train_options(opts, explored, opts.prior, seed, opts.iters);
        train_opts.fit_rows = None;
        let model = fit_stream(name, columns, &sample, &train_opts, &|_| {
            self.check(ControlFlow::Continue(()))
        })?;
        let relevance = ard::ranked(&model.params);
        let chosen = ard::kept(&relevance).max(2);
        Ok((
            chosen,
            Some(LatentChoice {
                explored,
                rows: sample.nrows(),
                relevance,
                chosen,
            }),
        ))
    }

    /// Automatic M: fit each candidate M (with the stream's Q, prior and seed, `auto_m.iters`
    /// iterations) and choose by `auto_m.criterion`:
    /// - `used`: the largest M whose inducing points are nearly all used as states — at least
    ///   `used_fraction` of them are the hard state of some training row. With the separation
    ///   prior, inducing points beyond the data's clusters are left empty or crowd together,
    ///   so states-used stops growing with M; this is the elbow of that curve. When no
    ///   candidate qualifies, the smallest is taken.
    /// - `held-out`: the fits are over the sweep's rows of [`held_out_split`], each held-out
    ///   row placed with the model fixed and its bound read ([`GplvmModel::held_out_bound`]);
    ///   the smallest M within a standard error of the best ([`one_se_choice`]).
    fn choose_m(
        &self,
        opts: &StreamOptions,
        q: usize,
        name: &str,
        columns: &[String],
        y: &Mat<f64>,
        seed: u64,
    ) -> Result<AutoMCurve, TrainError> {
        let config = &self.config;
        let split = (config.auto_m.criterion == MCriterion::HeldOut)
            .then(|| held_out_split(y, seed))
            .filter(|(_, held)| held.nrows() > 0);
        let fit_y = split.as_ref().map_or(y, |(fit, _)| fit);
        let mut candidates: Vec<usize> = config
            .auto_m
            .candidates
            .iter()
            .copied()
            .filter(|&m| m <= fit_y.nrows())
            .collect();
        candidates.sort_unstable();
        candidates.dedup();
        let mut points = Vec::with_capacity(candidates.len());
        let mut held_out = Vec::with_capacity(candidates.len());
        for (index, &m) in candidates.iter().enumerate() {
            let of = candidates.len();
            if !self.check((self.events)(Event::Candidate {
                stream: name,
                m,
                index,
                of,
            })) {
                return Err(TrainError::Cancelled);
            }
            let o = StreamOptions {
                inducing: m,
                ..opts.clone()
            };
            let mut train_opts = train_options(&o, q, opts.prior, seed, config.auto_m.iters);
            if split.is_some() {
                train_opts.fit_rows = None;
            }
            let model = fit_stream(name, columns, fit_y, &train_opts, &|_| {
                self.check(ControlFlow::Continue(()))
            })?;
            if let Some((_, held)) = &split {
                held_out.push(model.held_out_bound(held.as_ref()).map_err(|source| {
                    TrainError::HeldOut {
                        stream: name.into(),
                        source,
                    }
                })?);
            }
            let a = model.assign_training();
            points.push(AutoMPoint {
                m,
                states_used: a.states_used(),
                elbo_per_point: model.fit.elbo / model.fitted_rows() as f64,
                min_separation: model.min_separation(),
                held_out: None,
                held_out_se: None,
            });
        }
        let chosen = if split.is_some() && !points.is_empty() {
            let choice = one_se_choice(&held_out);
            for (p, (mean, se)) in points.iter_mut().zip(choice.curve) {
                (p.held_out, p.held_out_se) = (Some(mean), Some(se));
            }
            Some(points[choice.chosen].m)
        } else {
            points
                .iter()
                .filter(|p| p.states_used as f64 >= config.auto_m.used_fraction * p.m as f64)
                .map(|p| p.m)
                .max()
        };
        Ok(AutoMCurve {
            chosen: chosen
                .or(candidates.first().copied())
                .unwrap_or(opts.inducing),
            points,
        })
    }

    /// The network's structure and parameters over all streams (after choosing the streams'
    /// numbers of states with it, when asked), and the assembled model.
    ///
    /// With `score = "auto"`, automatic states and a question to answer (the evaluation's
    /// target, a discrete stream, and its evidence), both [`Pipeline`]s are run — tables
    /// (states by J with BIC, then the score by held-out log-likelihood) and trees (states by
    /// J with BIC-tree, tree CPTs) — and the one whose network, learned without the validation
    /// fold, gives that fold's target the higher conditional log-likelihood given its evidence
    /// is kept; without a question, tables. `retrain` (the previous model's pipeline and the
    /// retrained stream) runs only that pipeline and chooses only that stream's K, the others
    /// keeping their states, so that an edit in the explorer changes one thing.
    fn network(
        &self,
        models: Vec<Option<StreamModel>>,
        retrain: Option<(Pipeline, usize)>,
    ) -> Result<PipelineModel, TrainError> {
        let (data, config) = (self.data, &self.config);
        let specs = &data.manifest.streams;
        let automatic = config.states.rule.has_k() && config.states.automatic;
        let weighable = automatic && config.bn.score == ScoreName::Auto;
        let asked = config.evaluate.question(specs);
        let refine = asked.clone().filter(|_| automatic && config.states.refine);
        let question = asked.clone().filter(|_| weighable);
        let pipelines = match retrain.map(|r| r.0).filter(|_| weighable) {
            Some(p) => vec![p],
            None if question.is_some() => vec![Pipeline::Tables, Pipeline::Trees],
            None => vec![Pipeline::Tables],
        };
        if automatic && !self.check((self.events)(Event::Stage("states"))) {
            return Err(TrainError::Cancelled);
        }
        let mut runs = Vec::with_capacity(pipelines.len());
        for &pipeline in &pipelines {
            let mut ms = models.clone();
            if automatic {
                let j = pipeline.states_score(config);
                self.choose_states(&mut ms, j, refine.as_ref(), retrain.map(|r| r.1))?;
            }
            let discrete = discretise(data, &self.rows, &ms, config.bn.evidence);
            let held = OnceCell::new();
            let held = || held.get_or_init(|| HeldOut::new(config, &discrete));
            // The tables' score by the validation fold's log-likelihood, keeping its fold
            // network for the weighing of the pipelines.
            let (score, fold_net) = match (pipeline, config.bn.score) {
                (Pipeline::Trees, _) | (_, ScoreName::BicTree) => (Score::BicTree, None),
                (Pipeline::Tables, ScoreName::Auto) => {
                    let (candidates, held) = (score_candidates(), held());
                    let mut nets = candidates
                        .par_iter()
                        .map(|&score| held.network(config, score))
                        .collect::<Result<Vec<_>, _>>()?;
                    let ll: Vec<f64> = nets.iter().map(|n| held.log_likelihood(n)).collect();
                    let best = argmax(&ll);
                    (candidates[best], Some(nets.swap_remove(best)))
                }
                (_, ScoreName::BdeuTree) => (Score::BdeuTree(config.bn.ess), None),
                (_, ScoreName::Bic) => (Score::Bic, None),
                (_, ScoreName::Bdeu) => (Score::Bdeu(config.bn.ess), None),
            };
            // With a question, the network the score learns without the validation fold: the
            // pipelines are weighed by its held-out ln p(target | evidence), and the question's
            // evidence is chosen by it ([`question_check`]).
            let fold_net = match (fold_net, &asked) {
                (Some(net), _) => Some(net),
                (None, Some(_)) => Some(held().network(config, score)?),
                (None, None) => None,
            };
            let weight = match (&question, pipelines.len(), &fold_net) {
                (Some((target, evidence)), 2, Some(net)) => {
                    Some(held().conditional(net, *target, evidence)?)
                }
                _ => None,
            };
            runs.push((pipeline, ms, discrete, score, weight, fold_net));
        }
        if !self.check((self.events)(Event::Stage("network"))) {
            return Err(TrainError::Cancelled);
        }
        let mut weighed = String::new();
        let chosen = match (&question, runs.as_slice()) {
            (Some((target, _)), [tables, trees]) => {
                let ll = [tables.4, trees.4].map(|w| w.expect("weighed"));
                weighed = format!(
                    "; tables or trees by held-out ln p({} | evidence): {:.1} / {:.1}",
                    specs[*target].name, ll[0], ll[1]
                );
                // Ties to tables, the simpler model class.
                usize::from(ll[1] > ll[0])
            }
            _ => 0,
        };
        let (pipeline, models, discrete, score, _, fold_net) = runs.swap_remove(chosen);
        let question_check = match (&asked, &fold_net) {
            (Some((target, evidence)), Some(net)) => Some(question_check(
                config, &discrete, &models, net, *target, evidence,
            )?),
            _ => None,
        };
        let soft_used = discrete.soft.iter().any(Option::is_some);
        let (parents, skeleton) = final_structure(config, &discrete, score)?;
        let rows = Rows::of(score);
        let network = fit_network(config, &models, &discrete, &parents, score)?;
        let search = format!(
            "{} search, {}{}, at most {} parents, {} evidence, CPTs: BDeu posterior mean (ess {}){}",
            if self.exact() {
                "exact"
            } else {
                "hill-climbing"
            },
            score,
            if config.bn.score == ScoreName::Auto {
                " (by held-out log-likelihood)"
            } else {
                ""
            },
            config.bn.max_parents,
            if soft_used { "soft (EM)" } else { "hard" },
            config.bn.parameter_ess,
            if rows != Rows::Table {
                ", rows tied by each family's tree"
            } else {
                ""
            },
        ) + &refine.map_or(String::new(), |(target, _)| {
            format!(
                "; evidence streams' states by held-out ln p({} | evidence)",
                specs[target].name
            )
        }) + &weighed
            + &skeleton.map_or(String::new(), |k| {
                format!(
                    "; within the {} pairs joined in at least half of {} bootstrap resamples",
                    k.kept, k.resamples
                )
            });
        PipelineModel::new(
            config.clone(),
            specs.clone(),
            models,
            LearnedNetwork {
                network,
                search,
                score,
                pipeline,
                question_check,
            },
            self.rows.len(),
        )
        .map_err(TrainError::Parameters)
    }

    /// Sets each stream's number of states (merged, or a naive rule's) by the joint criterion
    /// of [`super::state_count`] over `states.candidates` (a stream whose K is fixed keeps it),
    /// then, given a question (target, evidence), each evidence stream's by the validation
    /// fold's Σ ln p(target | evidence) ([`super::state_count::refine`]). With `only` (a
    /// retrain), only that stream's K is chosen; the others keep theirs and the curves they
    /// were chosen from, or take the K the configuration fixes. A naive rule's level of K is
    /// its bins at K of the stream's model-space rows, its emission their Gaussians
    /// ([`Level::naive`]), as the report's naive baselines are chosen.
    fn choose_states(
        &self,
        models: &mut [Option<StreamModel>],
        score: Score,
        question: Option<&(usize, Vec<usize>)>,
        only: Option<usize>,
    ) -> Result<(), TrainError> {
        let config = &self.config;
        let base = discretise(self.data, &self.rows, models, EvidenceMode::Hard);
        let (streams, bins): (Vec<StreamLevels>, Vec<Option<Vec<NaiveBins>>>) = models
            .iter()
            .enumerate()
            .filter_map(|(s, m)| {
                let m = m.as_ref()?;
                if m.paper_states() {
                    return None;
                }
                let p = &m.gplvm.params;
                let spec = &self.data.manifest.streams[s];
                let name = &spec.name;
                // A fixed K is the stream's only candidate, and so is the current K of a stream
                // a retrain leaves alone; otherwise the candidates and the stream's current K,
                // where the choice starts.
                let (mut ks, from) = match config.k_fixed(name, spec.columns.len(), p.m()) {
                    Some(k) => (vec![], k.clamp(1, p.m())),
                    None if only.is_some_and(|o| o != s) => (vec![], m.k()),
                    None => (config.states.candidates_within(p.m()), m.k()),
                };
                ks.push(from);
                ks.sort_unstable();
                ks.dedup();
                let (levels, bins): (Vec<Level>, _) = match (&m.naive, &m.states) {
                    (Some(n), _) => {
                        let y = m.gplvm.y.as_ref();
                        let seed = config.seed.wrapping_add(s as u64);
                        let bins = NaiveBins::candidates(n.bins.rule(), y, &ks, seed);
                        (
                            bins.iter().map(|b| Level::naive(b, y)).collect(),
                            Some(bins),
                        )
                    }
                    (None, Some(merged)) => {
                        let resp = m
                            .mixture
                            .responsibilities(p.x_mean.as_ref(), p.x_var.as_ref());
                        let levels = ks
                            .iter()
                            .map(|&k| {
                                Level::merged(
                                    merged.hierarchy.level(k),
                                    resp.as_ref(),
                                    p.x_mean.as_ref(),
                                    config.states.emission,
                                )
                            })
                            .collect();
                        (levels, None)
                    }
                    (None, None) => unreachable!("left out above"),
                };
                // Where the choice starts: the current K, or the nearest K the bins have.
                Some((StreamLevels::starting_near(s, levels, from), bins))
            })
            .unzip();
        let search = |d: &DiscreteData, shared: Shared<'_>| {
            learn_structure_shared(config, d, score, Some(shared))
                .map(|(_, score, fresh)| (score, fresh))
        };
        let cancelled = || self.cancelled.load(Ordering::Relaxed);
        let (mut at, curves): (Vec<usize>, Vec<StatesCurve>) =
            choose(&base, &streams, config.states.sweeps, &search, &cancelled)?
                .into_iter()
                .unzip();
        let target_points = match question {
            Some((target, evidence)) => {
                let which: Vec<bool> = streams
                    .iter()
                    .map(|st| evidence.contains(&st.var))
                    .collect();
                let criterion =
                    |d: &DiscreteData| held_out_conditional(config, d, score, *target, evidence);
                refine(
                    &base,
                    &streams,
                    &mut at,
                    &which,
                    &criterion,
                    config.states.coarser_se,
                    &cancelled,
                )?
            }
            None => vec![None; streams.len()],
        };
        let streams_and_bins = streams.iter().zip(bins);
        for ((((st, bins), i), curve), points) in
            streams_and_bins.zip(at).zip(curves).zip(target_points)
        {
            let name = &self.data.manifest.streams[st.var].name;
            // A stream the retrain leaves alone keeps its states, unless the configuration
            // now fixes its K (an edit in the explorer); a one-column stream's K = M stays.
            if only.is_some_and(|o| o != st.var) && config.states_fixed(name).is_none() {
                continue;
            }
            let k = st.levels[i].k;
            let target_curve = points
                .zip(question)
                .map(|(points, (target, _))| TargetCurve {
                    target: self.data.manifest.streams[*target].name.clone(),
                    chosen: k,
                    points,
                });
            let m = models[st.var].as_mut().expect("a stream with states");
            match bins {
                Some(mut bins) => {
                    let p = &m.gplvm;
                    let (mut naive, mixture) = NaiveStates::fit(
                        bins.swap_remove(i),
                        p.y.as_ref(),
                        p.params.x_mean.as_ref(),
                    )
                    .map_err(|source| TrainError::Mixture {
                        stream: name.clone(),
                        source,
                    })?;
                    naive.curve = Some(curve);
                    naive.target_curve = target_curve;
                    m.naive = Some(naive);
                    m.mixture = mixture;
                }
                None => {
                    let merged = m.states.as_mut().expect("a merged stream");
                    merged.k = k;
                    merged.curve = Some(curve);
                    merged.target_curve = target_curve;
                }
            }
        }
        Ok(())
    }

    fn exact(&self) -> bool {
        exact_search_for(&self.config, self.data.manifest.streams.len())
    }
}

/// One GP-LVM fit of a stream; `keep_going(progress)` is asked after every optimiser step and
/// stops the fit when it says no.
fn fit_stream(
    name: &str,
    columns: &[String],
    y: &Mat<f64>,
    opts: &TrainOptions,
    keep_going: &dyn Fn(&Progress<'_>) -> bool,
) -> Result<GplvmModel, TrainError> {
    GplvmModel::train(columns.to_vec(), y.as_ref(), opts, |p| {
        if keep_going(p) {
            ControlFlow::Continue(())
        } else {
            ControlFlow::Break(())
        }
    })
    .map_err(|source| TrainError::Gplvm {
        stream: name.into(),
        source,
    })
}

/// The network's CPTs over `discrete` for the structure `parents`, as training fits them:
/// BDeu posterior means (`bn.parameter_ess`), rows tied as `score` ties them; by EM when a
/// column holds soft evidence (each row's state weights turned into likelihoods by the
/// stream's state prior, [`soft_as_likelihoods`]).
pub(super) fn fit_network(
    config: &PipelineConfig,
    models: &[Option<StreamModel>],
    discrete: &DiscreteData,
    parents: &[Vec<usize>],
    score: Score,
) -> Result<crate::bn::Network, TrainError> {
    let est = Estimator::Bdeu(config.bn.parameter_ess);
    let rows = Rows::of(score);
    if !discrete.soft.iter().any(Option::is_some) {
        return Ok(fit_parameters_with(
            discrete, parents, est, rows, "latentbn",
        ));
    }
    let priors: Vec<Option<Vec<f64>>> = models
        .iter()
        .map(|m| m.as_ref().and_then(StreamModel::state_prior))
        .collect();
    let likelihoods = soft_as_likelihoods(discrete, &priors);
    fit_parameters_em(&likelihoods, parents, est, rows, "latentbn", 50, 1e-6)
        .map(|f| f.network)
        .map_err(|e| TrainError::Parameters(e.to_string()))
}

/// The question asked of the validation fold of `discrete` (the training rows' states) with
/// hard and with soft evidence ([`QuestionCheck`]), by `net`, the network learned without the
/// fold: a continuous evidence stream's soft evidence on a row is its states' likelihoods from
/// the row's fitted q(x) (`StreamModel::state_likelihoods`), as the evaluation's soft column
/// is from a test row's q(x*).
fn question_check(
    config: &PipelineConfig,
    discrete: &DiscreteData,
    models: &[Option<StreamModel>],
    net: &crate::bn::Network,
    target: usize,
    evidence: &[usize],
) -> Result<QuestionCheck, TrainError> {
    let held = HeldOut::new(config, discrete);
    let likelihoods: Vec<Option<Mat<f64>>> = (models.iter().enumerate())
        .map(|(v, m)| {
            (m.as_ref())
                .filter(|_| evidence.contains(&v))
                .map(|m| m.state_likelihoods(&m.assign_training()))
        })
        .collect();
    let hard = held.conditional_given(net, target, &|r| discrete.hard_evidence(r, evidence))?;
    let soft = held.conditional_given(net, target, &|r| {
        soft_evidence(discrete, r, evidence, |v| likelihoods[v].as_ref())
    })?;
    Ok(QuestionCheck {
        rows: hard.len(),
        hard: hard.iter().sum(),
        soft: soft.iter().sum(),
    })
}

/// `take` of `y`'s rows drawn at random (seeded), in increasing order, plus for a column the
/// draw leaves unobserved (one seen in few rows) the first row that observes it, so that the
/// exploratory fit sees every column the stream's fit does.
fn explore_rows(y: &Mat<f64>, take: usize, seed: u64) -> Vec<usize> {
    let (n, d) = (y.nrows(), y.ncols());
    let mut rows = fit_subset(n, take, &mut StdRng::seed_from_u64(seed));
    for j in 0..d {
        if rows.iter().all(|&i| y[(i, j)].is_nan())
            && let Some(i) = (0..n).find(|&i| !y[(i, j)].is_nan())
        {
            rows.push(i);
        }
    }
    rows.sort_unstable();
    rows
}

/// Rows held out of a stream's M sweep (`auto_m.criterion = "held-out"`): a fifth of its
/// training rows, at most this many — enough for the error of a mean bound per row to be a
/// small fraction of the differences between Ms.
pub const HELD_OUT_ROWS: usize = 1000;
/// The sweep's fits are over at most this many of the other rows: each candidate is fitted,
/// so the sweep costs about as much as one fit of the default 4 000 rows at M = 32.
pub const SWEEP_FIT_ROWS: usize = 2000;

/// A stream's training rows `y` split for its held-out M sweep, by the stream's seed: the
/// rows the candidates are fitted to and the rows they are judged on (none with fewer than two
/// rows). A column that only held-out rows observe has its first such row moved to the fitted
/// ones, so that every candidate fits every column the stream's fit does.
fn held_out_split(y: &Mat<f64>, seed: u64) -> (Mat<f64>, Mat<f64>) {
    let (n, d) = (y.nrows(), y.ncols());
    let take = if n < 2 {
        0
    } else {
        (n / 5).clamp(1, HELD_OUT_ROWS)
    };
    let mut rng = StdRng::seed_from_u64(seed);
    let mut held = vec![false; n];
    for i in fit_subset(n, take, &mut rng) {
        held[i] = true;
    }
    for j in 0..d {
        let seen = |i: usize| !y[(i, j)].is_nan();
        if !(0..n).any(|i| !held[i] && seen(i))
            && let Some(i) = (0..n).find(|&i| seen(i))
        {
            held[i] = false;
        }
    }
    let mut rest: Vec<usize> = (0..n).filter(|&i| !held[i]).collect();
    if rest.len() > SWEEP_FIT_ROWS {
        let keep = explore_rows(&matrix_rows(y.as_ref(), &rest), SWEEP_FIT_ROWS, seed);
        rest = keep.into_iter().map(|i| rest[i]).collect();
    }
    let held: Vec<usize> = (0..n).filter(|&i| held[i]).collect();
    (
        matrix_rows(y.as_ref(), &rest),
        matrix_rows(y.as_ref(), &held),
    )
}

/// The held-out M sweep's choice: per candidate the mean held-out bound per row and the
/// standard error of its paired per-row difference to the best candidate, and the chosen
/// candidate — the first (smallest M) whose mean is within that error of the best's (the
/// one-standard-error rule, Breiman et al. 1984): the fewest inducing points the held-out
/// rows cannot tell from the best.
struct OneSe {
    curve: Vec<(f64, f64)>,
    chosen: usize,
}

/// [`OneSe`] of `bounds` (one vector of per-row bounds per candidate, in increasing M, each
/// over the same rows).
fn one_se_choice(bounds: &[Vec<f64>]) -> OneSe {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let means: Vec<f64> = bounds.iter().map(|b| mean(b)).collect();
    let best = (0..means.len())
        .max_by(|&a, &b| means[a].total_cmp(&means[b]))
        .unwrap_or(0);
    let curve: Vec<(f64, f64)> = bounds
        .iter()
        .zip(&means)
        .map(|(b, &m)| {
            let d: Vec<f64> = bounds[best].iter().zip(b).map(|(x, y)| x - y).collect();
            let dm = mean(&d);
            let n = d.len() as f64;
            let var = d.iter().map(|x| (x - dm).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            (m, (var / n.max(1.0)).sqrt())
        })
        .collect();
    let chosen = (0..curve.len())
        .find(|&i| means[best] - curve[i].0 <= curve[i].1)
        .unwrap_or(best);
    OneSe { curve, chosen }
}

/// Rows of the exploratory fit that chooses Q (`latent = "auto"`): ARD's lengthscales are a
/// few numbers, and a fit over fewer rows leans on the prior, so the dimensions it keeps are
/// the ones the data insist on; it costs about half a fit of the default 4 000 rows at Q = 2.
pub const EXPLORE_ROWS: usize = 1000;

fn train_options(
    opts: &StreamOptions,
    q: usize,
    prior: bool,
    seed: u64,
    iters: usize,
) -> TrainOptions {
    TrainOptions {
        latent_dim: q,
        inducing: opts.inducing,
        max_iters: iters,
        seed,
        prior: prior.then_some(SeparationPrior {
            beta: opts.prior_beta,
            width: opts.prior_width,
        }),
        standardise: true,
        fit_rows: Some(opts.fit_rows),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-standard-error rule takes the smallest candidate whose mean is within the
    /// paired error of the best's: a candidate below the best by one constant (error 0) is
    /// out, one below by less than its noise is in.
    #[test]
    fn the_held_out_choice_is_the_smallest_within_a_standard_error() {
        let noise = |i: usize| if i.is_multiple_of(2) { 0.5 } else { -0.5 };
        let best: Vec<f64> = (0..100).map(|i| -1.0 + noise(i) * 0.1).collect();
        let far: Vec<f64> = best.iter().map(|b| b - 0.2).collect();
        let near: Vec<f64> = (0..100)
            .map(|i| best[i] - 0.01 + noise(i / 2) * 0.3)
            .collect();
        let c = one_se_choice(&[far.clone(), near.clone(), best.clone()]);
        assert_eq!(c.chosen, 1, "{:?}", c.curve);
        // far is 0.2 below everywhere: its paired error is 0.
        assert!((c.curve[0].0 - (-1.2)).abs() < 1e-12 && c.curve[0].1 < 1e-12);
        // near's differences ±0.15 about 0.01: the error is their sd over √100.
        let se = c.curve[1].1;
        assert!(
            (se - 0.15 * (100.0f64 / 99.0).sqrt() / 10.0).abs() < 1e-9,
            "{se}"
        );
        assert_eq!(c.curve[2].1, 0.0);
        // Without the noisy candidate the best is taken.
        assert_eq!(one_se_choice(&[far, best]).chosen, 1);
    }

    /// The held-out split: a fifth of the rows held out (at most HELD_OUT_ROWS), the rest
    /// fitted (at most SWEEP_FIT_ROWS), disjoint; a column seen only in held-out rows is
    /// moved to the fitted ones.
    #[test]
    fn the_held_out_split_is_disjoint_and_fits_every_column() {
        let y = Mat::from_fn(50, 2, |i, j| {
            if j == 1 && i != 13 {
                f64::NAN
            } else {
                i as f64
            }
        });
        for seed in 0..20 {
            let (fit, held) = held_out_split(&y, seed);
            assert!((9..=10).contains(&held.nrows()), "{}", held.nrows());
            assert_eq!(fit.nrows() + held.nrows(), 50);
            assert!(
                (0..fit.nrows()).any(|i| !fit[(i, 1)].is_nan()),
                "seed {seed}"
            );
            let mut ids: Vec<f64> = (0..fit.nrows()).map(|i| fit[(i, 0)]).collect();
            ids.extend((0..held.nrows()).map(|i| held[(i, 0)]));
            ids.sort_by(f64::total_cmp);
            assert_eq!(ids, (0..50).map(|i| i as f64).collect::<Vec<_>>());
        }
        let big = Mat::from_fn(20_000, 1, |i, _| i as f64);
        let (fit, held) = held_out_split(&big, 1);
        assert_eq!((fit.nrows(), held.nrows()), (SWEEP_FIT_ROWS, HELD_OUT_ROWS));
        assert_eq!(held_out_split(&Mat::zeros(1, 1), 0).1.nrows(), 0);
    }

    /// The exploratory fit's rows: `take` distinct rows, in order, and a column observed in one
    /// row only brings that row in when the draw missed it.
    #[test]
    fn exploration_rows_see_every_column() {
        let n = 50;
        let y = Mat::from_fn(n, 2, |i, j| {
            if j == 1 && i != 37 {
                f64::NAN
            } else {
                i as f64
            }
        });
        for seed in 0..20 {
            let rows = explore_rows(&y, 5, seed);
            assert!(rows.windows(2).all(|w| w[0] < w[1]), "{rows:?}");
            assert!(rows.contains(&37), "{rows:?}");
            assert!((5..=6).contains(&rows.len()), "{rows:?}");
        }
        let full = Mat::from_fn(n, 2, |i, _| i as f64);
        assert_eq!(explore_rows(&full, 5, 3).len(), 5);
    }
}
