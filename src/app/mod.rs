//! The interactive explorer's UI, with no eframe in it (as `egui_demo_lib` is to
//! `egui_demo_app`): one [`Explorer`] drawn into any `egui::Ui`, so egui_kittest drives it
//! headless and the eframe shell (`latentbn app`) only hosts it.
//!
//! Training runs on a [`Worker`] thread: the UI polls its reports every frame (never blocks),
//! shows the stage and the current bound and the latent space moving, can cancel, and shows a
//! failure as a message. Saving, exporting and logging run on a second worker.
//!
//! | module | what |
//! |---|---|
//! | `frame` | one frame: the menu, status bar, streams panel, central view, shortcuts |
//! | `settings` | what persists between runs |
//! | `job` | the training jobs and the prepared run ([`Trained`]) |
//! | `streams` | the streams panel: Q, M, prior, iterations; retrain one stream |
//! | `sweep` | the M sweep: one stream at each M side by side, click one to take it |
//! | `question` | the question panel: the target Table I predicts and its evidence groups |
//! | `latent` | the latent view: zoom, pan, hover, colour by, with/without prior |
//! | `network` | the graph with posterior bars and evidence |
//! | `results` | Table I, Fig. 2 and its 3D orbit view |
//! | `files` | path dialogs, save, export, rerun |

pub mod files;
mod frame;
pub mod job;
pub mod latent;
pub mod network;
pub mod question;
pub mod results;
pub mod settings;
pub mod streams;
pub mod sweep;

pub use job::{Progress, Trained};
pub use settings::{Settings, Source, View};

use crate::figures::Figure;
use crate::figures::latent::LatentView;
use crate::pipeline::worker::{Report, Worker};
use files::{Dialog, Purpose};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where training stands.
pub enum Status {
    Training {
        stage: String,
        /// The latest step: a stream's iteration and bound, or an automatic-M candidate.
        detail: Option<String>,
        /// How far the latest fit is (iterations done / iterations).
        fraction: f32,
    },
    Ready,
    Cancelled,
    Failed(String),
}

/// Failures in the status bar.
const ERROR: egui::Color32 = egui::Color32::from_rgb(200, 30, 30);

/// How often the UI redraws while a job runs (on a GPU; see [`Explorer::refresh`]).
pub const REFRESH: Duration = Duration::from_millis(250);

/// A training stream's latest latent space: when it came, the view, and the inducing points
/// owning a row's ψ1 state.
struct Live {
    at: Instant,
    view: LatentView,
    in_use: usize,
}

/// The explorer: data, training, views.
pub struct Explorer {
    pub settings: Settings,
    pub status: Status,
    pub trained: Option<Arc<Trained>>,
    /// How often to redraw while a job runs. Without a GPU every frame is drawn in software
    /// (≈0.1 s of CPU on this project's 2-core machines), time taken from training: the host
    /// sets a slower refresh then. Input always redraws at once.
    pub refresh: Duration,
    /// The last file job's outcome (text, whether it failed).
    pub message: Option<(String, bool)>,
    /// When the running job started, and how long the last one took.
    started: Instant,
    pub took: Option<Duration>,
    /// How long the last job took to complete its run (after "ready", in the background).
    pub completed: Option<Duration>,
    /// Counts trained runs: views made from an older run are remade.
    generation: u64,
    worker: Option<Worker<Progress, Trained>>,
    /// A cancelled job still finishing its current step (its result is dropped); the next job
    /// waits for it on its own thread, so the two never write the same files at once.
    retired: Option<Worker<Progress, Trained>>,
    side_job: Option<Worker<(), String>>,
    /// The latest latent space of each stream while it trains, and when it came.
    live: BTreeMap<String, Live>,
    /// The stream whose moving latent space is shown when the selected one has none: kept
    /// while it keeps moving (two streams train at once; switching would flicker).
    live_stream: Option<String>,
    dialog: Option<Dialog>,
    pub latent: latent::LatentPanel,
    pub network: network::NetworkPanel,
    pub affordance: results::AffordancePanel,
    /// The streams panel's filter (shown when there are many streams).
    stream_filter: String,
    /// What the running job's run is, for [`Settings::last_run`] once it completes.
    remember: Remember,
    /// The streams the running job has fitted (listed before the first run is ready).
    fitted: std::collections::BTreeSet<String>,
    /// The last M sweep, running or done.
    pub sweep: Option<sweep::Sweep>,
}

/// What a job's complete run is to the next launch.
enum Remember {
    /// Nothing to keep (a job of the tests, or none).
    Nothing,
    /// Trained here with the settings' source and configuration; kept in
    /// [`Settings::kept_run`].
    Trained,
    /// The last run, reopened as it was recorded.
    Reopened(settings::LastRun),
    /// A run directory loaded by the user.
    Loaded(std::path::PathBuf),
}

impl Explorer {
    /// Starts training at once with `settings` (the built-in grasp world by default).
    pub fn new(settings: Settings) -> Explorer {
        let mut e = Explorer::idle(settings);
        e.retrain();
        e
    }

    /// Starts by loading a run directory (from `latentbn run` or the explorer's save) instead
    /// of training.
    pub fn with_run(settings: Settings, dir: std::path::PathBuf) -> Explorer {
        let mut e = Explorer::idle(settings);
        e.load_run(dir);
        e
    }

    fn idle(settings: Settings) -> Explorer {
        Explorer {
            settings,
            status: Status::Ready,
            trained: None,
            refresh: REFRESH,
            message: None,
            generation: 0,
            started: Instant::now(),
            took: None,
            completed: None,
            worker: None,
            retired: None,
            side_job: None,
            live: BTreeMap::new(),
            live_stream: None,
            dialog: None,
            latent: Default::default(),
            network: Default::default(),
            affordance: Default::default(),
            stream_filter: String::new(),
            remember: Remember::Nothing,
            fitted: Default::default(),
            sweep: None,
        }
    }

    /// Starts a background job producing a run (cancelling the one running; the new job
    /// starts once the old one has ended). Training, retraining and loading go through here;
    /// so can any other job (tests inject failures with it).
    pub fn run_job(
        &mut self,
        stage: &str,
        job: impl FnOnce(&job::Ctx) -> Result<Trained, String> + Send + 'static,
    ) {
        let previous = self.worker.take().or_else(|| self.retired.take());
        if let Some(p) = &previous {
            p.cancel();
        }
        // Training takes the cores: a sweep in progress stops (its Ms done so far stay).
        if let Some(s) = &mut self.sweep {
            s.cancel();
        }
        self.live.clear();
        self.fitted.clear();
        self.status = Status::Training {
            stage: stage.into(),
            detail: None,
            fraction: 0.0,
        };
        self.started = Instant::now();
        self.completed = None;
        self.remember = Remember::Nothing;
        self.worker = Some(Worker::spawn(move |ctx| {
            if let Some(mut p) = previous {
                p.stop(Duration::from_secs(600));
            }
            job(ctx)
        }));
    }

    /// (Re)trains everything in the background.
    pub fn retrain(&mut self) {
        let (source, workdir, config) = (
            self.settings.source.clone(),
            self.settings.workdir.clone(),
            self.settings.config.clone(),
        );
        let kept = self.settings.kept_run();
        self.run_job("starting", move |ctx| {
            job::train_all(ctx, &source, &workdir, &config, &kept)
        });
        self.remember = Remember::Trained;
    }

    /// Retrains one stream with its options from the streams panel, warm from its current
    /// fit, then the network: ready once the stream, its states, the network and Table I are,
    /// the rest following in the background.
    pub fn retrain_stream(&mut self, stream: &str) {
        let Some(t) = self.trained.clone() else {
            return;
        };
        let (config, stream) = (self.settings.config.clone(), stream.to_string());
        let kept = self.settings.kept_run();
        self.run_job("starting", move |ctx| {
            job::train_one(ctx, &t, &config, &stream, &kept)
        });
        self.remember = Remember::Trained;
    }

    /// Opens the run last open when it still matches the settings' data and configuration
    /// ([`settings::LastRun::reopens`]), else trains (what `latentbn app` without a directory
    /// does). A kept run that no longer loads is trained again, saying why.
    pub fn resume(settings: Settings) -> Explorer {
        let last = settings.last_run.clone().filter(|l| {
            crate::pipeline::RunDir::own_data(&l.dir).is_some_and(|d| l.reopens(&settings, &d))
        });
        let mut e = Explorer::idle(settings);
        let Some(last) = last else {
            e.retrain();
            return e;
        };
        let (source, workdir, config) = (
            e.settings.source.clone(),
            e.settings.workdir.clone(),
            e.settings.config.clone(),
        );
        let kept = e.settings.kept_run();
        let dir = last.dir.clone();
        e.run_job("reopening the last run", move |ctx| {
            match job::load_run(ctx, &dir, None) {
                Ok(t) => Ok(t),
                Err(_) if ctx.cancelled() => Err("cancelled".into()),
                Err(why) => {
                    eprintln!("warning: the last run did not reopen ({why}); training again");
                    job::train_all(ctx, &source, &workdir, &config, &kept)
                }
            }
        });
        e.remember = Remember::Reopened(last);
        e
    }

    /// Sweeps `stream`'s M on the run shown ([`sweep::Sweep`]) and shows the grid.
    pub fn sweep_stream(&mut self, stream: &str) {
        let Some(t) = self.trained.clone() else {
            return;
        };
        // A sweep in progress is dropped: its worker ends at its next step on its own.
        if let Some(old) = self.sweep.take() {
            old.cancel();
        }
        let config = self.settings.config.clone();
        self.sweep = Some(sweep::Sweep::start(t, config, stream));
        self.settings.view = View::Sweep;
    }

    /// Takes the sweep's run at `m`: the stream's M is set to it and that run becomes the
    /// explorer's (ready at once, completed in the background).
    pub fn take_swept(&mut self, m: usize) {
        let (Some(t), Some(s)) = (self.trained.clone(), self.sweep.as_ref()) else {
            return;
        };
        let Some(done) = s.done.iter().find(|d| d.m == m) else {
            return;
        };
        let (stream, model) = (s.stream.clone(), (*done.model).clone());
        self.settings.config.stream_overrides_mut(&stream).inducing = Some(m);
        let config = self.settings.config.clone();
        let kept = self.settings.kept_run();
        self.run_job(&format!("taking M = {m}"), move |ctx| {
            job::take(ctx, &t, model, &config, &stream, &kept)
        });
        self.remember = Remember::Trained;
        self.settings.stream = self.sweep.as_ref().map(|s| s.stream.clone());
        self.settings.view = View::Latent;
    }

    /// Opens a data directory and trains on it.
    pub fn open_data(&mut self, dir: std::path::PathBuf) {
        self.switch_data(Source::Directory(dir));
    }

    /// Trains on other data: the per-stream options of the old streams do not carry over
    /// (training refuses overrides naming streams the data lacks).
    fn switch_data(&mut self, source: Source) {
        self.settings.source = source;
        self.settings.stream = None;
        self.settings.config.streams.clear();
        self.settings.config.evaluate.target = None;
        self.settings.config.evaluate.evidence_groups = None;
        self.retrain();
    }

    /// Loads a run directory (its data beside it, or the current data); it becomes the run
    /// the next launch reopens, its data what "Retrain all" trains on.
    pub fn load_run(&mut self, dir: std::path::PathBuf) {
        let data = self.trained.as_ref().map(|t| t.data_dir.clone());
        self.settings.run_dir = dir.clone();
        let loaded = dir.clone();
        self.run_job(job::LOADING, move |ctx| {
            job::load_run(ctx, &dir, data.as_deref())
        });
        self.remember = Remember::Loaded(loaded);
    }

    /// Records the run a job completed as the one the next launch reopens.
    fn remember_run(&mut self, t: &Trained) {
        let s = &mut self.settings;
        let (dir, source) = match std::mem::replace(&mut self.remember, Remember::Nothing) {
            Remember::Nothing => return,
            Remember::Trained => (s.kept_run(), s.source.clone()),
            Remember::Reopened(last) => (last.dir, last.source),
            Remember::Loaded(dir) => {
                // The run's data is what is trained on from now: the built-in world where the
                // run was trained on it here, else its data directory.
                if t.data_dir != s.workdir {
                    s.source = Source::Directory(t.data_dir.clone());
                }
                (dir, s.source.clone())
            }
        };
        s.last_run = Some(settings::LastRun::new(dir, source, &s.config, &t.data_dir));
    }

    /// Cancels training: the UI is free at once (status `Cancelled`); the worker stops at its
    /// next check — the next optimiser step of a fit, or the end of data generation or
    /// evaluation (about a second at most in a release build).
    pub fn cancel(&mut self) {
        if let Some(w) = self.worker.take() {
            w.cancel();
            self.retired = Some(w);
            self.live.clear();
            // A run at a glance stays usable when its completion is stopped.
            if self.training() {
                self.status = Status::Cancelled;
            }
        }
    }

    /// Cancels the jobs and waits up to `timeout` for them to end (closing the window: no
    /// file is left half-written); whether they ended.
    pub fn shutdown(&mut self, timeout: Duration) -> bool {
        self.cancel();
        let retired = self.retired.take().is_none_or(|mut w| w.stop(timeout));
        let files = self.side_job.take().is_none_or(|mut w| w.stop(timeout));
        let sweep = self.sweep.as_mut().is_none_or(|s| s.stop(timeout));
        retired && files && sweep
    }

    /// Whether a training job is running (and the run it makes is not ready yet).
    pub fn training(&self) -> bool {
        matches!(self.status, Status::Training { .. })
    }

    /// Whether the run shown is ready at a glance and its job is still completing it (the
    /// discretisers' searches, a retrained stream's fit without the prior, Fig. 2).
    pub fn completing(&self) -> bool {
        !self.training() && self.worker.is_some()
    }

    /// Whether any job is running: training, or completing the run shown.
    pub fn working(&self) -> bool {
        self.worker.is_some()
    }

    /// Whether a file job (save, export, rerun) is running.
    pub fn busy_with_files(&self) -> bool {
        self.side_job.is_some()
    }

    /// The posterior of every stream given the network view's evidence.
    pub fn posteriors(&mut self) -> Option<network::Marginals> {
        let t = self.trained.clone()?;
        Some(self.network.posteriors(&t, self.generation).clone())
    }

    /// The latest latent space of a stream still training.
    pub fn live_view(&self, stream: &str) -> Option<&LatentView> {
        self.live.get(stream).map(|l| &l.view)
    }

    /// How many of a training stream's inducing points own a row's ψ1 state at its latest
    /// step: the most states K can be when the network chooses it at "ready".
    pub fn live_in_use(&self, stream: &str) -> Option<usize> {
        self.live.get(stream).map(|l| l.in_use)
    }

    /// The streams the running job has shown so far (the streams panel lists them before the
    /// first run is ready, and a retrained stream's line shows its fit as it goes).
    pub fn streams_so_far(&self) -> Vec<streams::Fitting> {
        self.live
            .iter()
            .map(|(s, l)| streams::Fitting {
                name: s.clone(),
                done: self.fitted.contains(s),
                m: l.view.inducing.len(),
                in_use: l.in_use,
            })
            .collect()
    }

    /// Runs `f` on the trained run on the file worker.
    fn side(&mut self, f: impl FnOnce(&Arc<Trained>) -> Result<String, String> + Send + 'static) {
        let Some(t) = self.trained.clone() else {
            self.message = Some(("nothing trained yet".into(), true));
            return;
        };
        self.message = Some(("working…".into(), false));
        self.side_job = Some(Worker::spawn(move |_| f(&t)));
    }

    /// Takes the workers' reports without blocking.
    pub fn poll(&mut self) {
        if let Some(s) = &mut self.sweep {
            s.poll();
        }
        while let Some(r) = self.worker.as_ref().and_then(Worker::poll) {
            match r {
                Report::Event(Progress::Stage(s)) => {
                    // A new stage: the last one's detail no longer applies.
                    if let Status::Training { stage, detail, .. } = &mut self.status {
                        *stage = s;
                        *detail = None;
                    }
                }
                Report::Event(Progress::Iteration {
                    stream,
                    iter,
                    max,
                    elbo,
                }) => self.step_done(
                    format!("{stream} iteration {iter}/{max} · bound {elbo:.1}"),
                    iter as f32 / max.max(1) as f32,
                ),
                Report::Event(Progress::Loading { part, done }) => {
                    self.step_done(format!("{part} {:.0} %", 100.0 * done), done as f32)
                }
                Report::Event(Progress::Candidate {
                    stream,
                    m,
                    index,
                    of,
                }) => self.step_done(
                    format!("{stream}: automatic M, trying M = {m} ({}/{of})", index + 1),
                    index as f32 / of.max(1) as f32,
                ),
                Report::Event(Progress::Latent {
                    stream,
                    view,
                    in_use,
                }) => {
                    let stale = self.live_stream.as_ref().is_none_or(|s| {
                        self.live
                            .get(s)
                            .is_none_or(|l| l.at.elapsed() > Duration::from_secs(1))
                    });
                    if stale {
                        self.live_stream = Some(stream.clone());
                    }
                    self.live.insert(
                        stream,
                        Live {
                            at: Instant::now(),
                            view: *view,
                            in_use,
                        },
                    );
                }
                Report::Event(Progress::StreamDone(stream)) => {
                    self.fitted.insert(stream);
                }
                Report::Event(Progress::Ready(job::Glance(t))) => {
                    self.took = Some(self.started.elapsed());
                    self.finished(t, true);
                }
                Report::Done(t) => {
                    self.worker = None;
                    // A job that sent its glance completes that run; a load is ready at once.
                    let fresh = self.training();
                    if fresh {
                        self.took = Some(self.started.elapsed());
                    }
                    self.completed = Some(self.started.elapsed());
                    self.finished(Arc::new(t), fresh);
                }
                Report::Failed(m) => {
                    self.worker = None;
                    self.status = Status::Failed(m);
                }
                Report::Cancelled => {
                    self.worker = None;
                    if self.training() {
                        self.status = Status::Cancelled;
                    }
                }
            }
        }
        if let Some(r) = self.side_job.as_ref().and_then(Worker::poll) {
            match r {
                Report::Done(m) => self.message = Some((m, false)),
                Report::Failed(m) => self.message = Some((m, true)),
                Report::Cancelled => self.message = Some(("cancelled".into(), true)),
                Report::Event(()) => return,
            }
            self.side_job = None;
        }
    }

    /// The status bar's latest step while training.
    fn step_done(&mut self, text: String, done: f32) {
        if let Status::Training {
            detail, fraction, ..
        } = &mut self.status
        {
            *detail = Some(text);
            *fraction = done;
        }
    }

    /// Installs a run: `fresh` for a new one (views made again, the stream and colouring
    /// checked against it), else the completion of the run at a glance shown now (the same
    /// model and network: the views and the evidence stay, remade where they draw what was
    /// added).
    fn finished(&mut self, t: Arc<Trained>, fresh: bool) {
        if t.complete {
            self.remember_run(&t);
        }
        if !fresh {
            self.trained = Some(t);
            self.generation += 1;
            self.log_to_rerun();
            return;
        }
        let run = t.run();
        let continuous = run.continuous_streams();
        if self
            .settings
            .stream
            .as_deref()
            .is_none_or(|s| !continuous.contains(&s))
        {
            self.settings.stream = continuous.first().map(|s| s.to_string());
        }
        let same_streams = self.trained.as_ref().is_some_and(|old| {
            old.model
                .network
                .vars
                .iter()
                .map(|v| (&v.name, v.card()))
                .eq(t.model.network.vars.iter().map(|v| (&v.name, v.card())))
        });
        // Colour by a stream the data has: the one chosen, else the question's target, else
        // the first discrete stream. "none" stays while the streams are the same (a retrain);
        // other data, or the first model of a session (whose stored "none" may be an earlier
        // data set's lack of a discrete stream), gets the default.
        let specs = &t.model.streams;
        let has = |name: &str| specs.iter().any(|s| s.name == name);
        let same_data = self.trained.as_ref().is_some_and(|old| {
            (old.model.streams.iter().map(|s| &s.name)).eq(specs.iter().map(|s| &s.name))
        });
        let stale = match self.settings.colour_by.as_deref() {
            Some(c) => !has(c),
            None => !same_data,
        };
        if stale {
            self.settings.colour_by =
                (t.model.target().map(|v| specs[v].name.clone())).or_else(|| {
                    specs
                        .iter()
                        .find(|s| s.kind == crate::dataset::StreamKind::Discrete)
                        .map(|s| s.name.clone())
                });
        }
        let complete = t.complete;
        self.trained = Some(t);
        self.generation += 1;
        self.latent.reset();
        self.affordance.reset();
        if !same_streams {
            self.network.reset();
        }
        self.live.clear();
        self.status = Status::Ready;
        if complete {
            self.log_to_rerun();
        }
    }

    /// Logs the run to rerun when the settings ask (a complete run only: once per job).
    fn log_to_rerun(&mut self) {
        if self.settings.rerun {
            let sink = self.settings.rerun_sink.clone();
            self.side(move |t| files::log_rerun(t, &sink));
        }
    }

    /// Opens the path dialog for `purpose`, starting from the folder last used.
    pub fn ask(&mut self, purpose: Purpose) {
        let start = match purpose {
            Purpose::OpenData => match &self.settings.source {
                Source::Directory(d) => d.clone(),
                Source::World(_) => self.settings.workdir.clone(),
            },
            Purpose::LoadRun | Purpose::SaveRun => self.settings.run_dir.clone(),
            Purpose::ExportFigure | Purpose::ExportAll => self.settings.export_dir.clone(),
        };
        self.dialog = Some(Dialog {
            purpose,
            path: start.display().to_string(),
        });
    }

    /// Acts on a path chosen in the dialog.
    pub fn chosen(&mut self, purpose: Purpose, path: std::path::PathBuf) {
        match purpose {
            Purpose::OpenData => self.open_data(path),
            Purpose::LoadRun => self.load_run(path),
            Purpose::SaveRun => {
                self.settings.run_dir = path.clone();
                let copy = matches!(self.settings.source, Source::World(_));
                self.side(move |t| files::save_run(t, &path, copy));
            }
            Purpose::ExportAll | Purpose::ExportFigure => {
                self.settings.export_dir = path.clone();
                let figure = (purpose == Purpose::ExportFigure).then(|| self.current_figure());
                let stream = self.settings.stream.clone();
                self.side(move |t| files::export(t, figure, stream.as_deref(), &path));
            }
        }
    }

    /// The figure the central view shows.
    fn current_figure(&self) -> Figure {
        match self.settings.view {
            View::Latent if self.settings.compare => Figure::LatentCompare,
            View::Latent => Figure::Latent,
            View::Network => Figure::Bn,
            View::Confusion => Figure::Confusion,
            View::Affordance => Figure::Affordance,
            View::Sweep => Figure::Latent,
        }
    }
}

impl Drop for Explorer {
    /// Closing the window cancels training; the worker ends on its own.
    fn drop(&mut self) {
        self.cancel();
    }
}
