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
//! | `settings` | what persists between runs |
//! | `job` | the training jobs and the prepared run ([`Trained`]) |
//! | `streams` | the streams panel: Q, M, prior, iterations; retrain one stream |
//! | `question` | the question panel: the target Table I predicts and its evidence groups |
//! | `latent` | the latent view: zoom, pan, hover, colour by, with/without prior |
//! | `network` | the graph with posterior bars and evidence |
//! | `results` | Table I, Fig. 2 and its 3D orbit view |
//! | `files` | path dialogs, save, export, rerun |

pub mod files;
pub mod job;
pub mod latent;
pub mod network;
pub mod question;
pub mod results;
pub mod settings;
pub mod streams;

pub use job::{Progress, Trained};
pub use settings::{Settings, Source, View};

use crate::figures::Figure;
use crate::figures::latent::LatentView;
use crate::pipeline::worker::{Report, Worker};
use egui::{Key, KeyboardShortcut, Modifiers};
use files::{Answer, Dialog, Purpose};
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

const OPEN: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
const LOAD: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::L);
const SAVE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
const EXPORT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::E);
const RETRAIN: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::R);
const QUIT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Q);
const CANCEL: KeyboardShortcut = KeyboardShortcut::new(Modifiers::NONE, Key::Escape);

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
    /// Counts trained runs: views made from an older run are remade.
    generation: u64,
    worker: Option<Worker<Progress, Trained>>,
    /// A cancelled job still finishing its current step (its result is dropped); the next job
    /// waits for it on its own thread, so the two never write the same files at once.
    retired: Option<Worker<Progress, Trained>>,
    side_job: Option<Worker<(), String>>,
    /// The latest latent space of each stream while it trains, and when it came.
    live: BTreeMap<String, (Instant, LatentView)>,
    /// The stream whose moving latent space is shown when the selected one has none: kept
    /// while it keeps moving (two streams train at once; switching would flicker).
    live_stream: Option<String>,
    dialog: Option<Dialog>,
    pub latent: latent::LatentPanel,
    pub network: network::NetworkPanel,
    pub affordance: results::AffordancePanel,
    /// The streams panel's filter (shown when there are many streams).
    stream_filter: String,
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
        self.live.clear();
        self.status = Status::Training {
            stage: stage.into(),
            detail: None,
            fraction: 0.0,
        };
        self.started = Instant::now();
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
        self.run_job("starting", move |ctx| {
            job::train_all(ctx, &source, &workdir, &config)
        });
    }

    /// Retrains one stream with its options from the streams panel, then the network.
    pub fn retrain_stream(&mut self, stream: &str) {
        let Some(t) = self.trained.clone() else {
            return;
        };
        let (config, stream) = (self.settings.config.clone(), stream.to_string());
        self.run_job("starting", move |ctx| {
            job::train_one(ctx, &t, &config, &stream)
        });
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

    /// Loads a run directory (its data beside it, or the current data).
    pub fn load_run(&mut self, dir: std::path::PathBuf) {
        let data = self.trained.as_ref().map(|t| t.data_dir.clone());
        self.settings.run_dir = dir.clone();
        self.run_job("loading", move |ctx| {
            job::load_run(ctx, &dir, data.as_deref())
        });
    }

    /// Cancels training: the UI is free at once (status `Cancelled`); the worker stops at its
    /// next check — the next optimiser step of a fit, or the end of data generation or
    /// evaluation (about a second at most in a release build).
    pub fn cancel(&mut self) {
        if let Some(w) = self.worker.take() {
            w.cancel();
            self.retired = Some(w);
            self.live.clear();
            self.status = Status::Cancelled;
        }
    }

    /// Cancels the jobs and waits up to `timeout` for them to end (closing the window: no
    /// file is left half-written); whether they ended.
    pub fn shutdown(&mut self, timeout: Duration) -> bool {
        self.cancel();
        let retired = self.retired.take().is_none_or(|mut w| w.stop(timeout));
        let files = self.side_job.take().is_none_or(|mut w| w.stop(timeout));
        retired && files
    }

    /// Whether a training job is running.
    pub fn training(&self) -> bool {
        matches!(self.status, Status::Training { .. })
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
        self.live.get(stream).map(|(_, v)| v)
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
        while let Some(r) = self.worker.as_ref().and_then(Worker::poll) {
            match r {
                Report::Event(Progress::Stage(s)) => {
                    if let Status::Training { stage, .. } = &mut self.status {
                        *stage = s;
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
                Report::Event(Progress::Candidate {
                    stream,
                    m,
                    index,
                    of,
                }) => self.step_done(
                    format!("{stream}: automatic M, trying M = {m} ({}/{of})", index + 1),
                    index as f32 / of.max(1) as f32,
                ),
                Report::Event(Progress::Latent { stream, view }) => {
                    let stale = self.live_stream.as_ref().is_none_or(|s| {
                        self.live
                            .get(s)
                            .is_none_or(|(at, _)| at.elapsed() > Duration::from_secs(1))
                    });
                    if stale {
                        self.live_stream = Some(stream.clone());
                    }
                    self.live.insert(stream, (Instant::now(), *view));
                }
                Report::Done(t) => {
                    self.worker = None;
                    self.took = Some(self.started.elapsed());
                    self.finished(t);
                }
                Report::Failed(m) => {
                    self.worker = None;
                    self.status = Status::Failed(m);
                }
                Report::Cancelled => {
                    self.worker = None;
                    self.status = Status::Cancelled;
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

    fn finished(&mut self, t: Trained) {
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
        // Colour by a stream the data has: the one chosen, else the question's target, else
        // the first discrete stream.
        let specs = &t.model.streams;
        let has = |name: &str| specs.iter().any(|s| s.name == name);
        if self.settings.colour_by.as_deref().is_some_and(|c| !has(c)) {
            self.settings.colour_by =
                (t.model.target().map(|v| specs[v].name.clone())).or_else(|| {
                    specs
                        .iter()
                        .find(|s| s.kind == crate::dataset::StreamKind::Discrete)
                        .map(|s| s.name.clone())
                });
        }
        let same_streams = self.trained.as_ref().is_some_and(|old| {
            old.model
                .network
                .vars
                .iter()
                .map(|v| (&v.name, v.card()))
                .eq(t.model.network.vars.iter().map(|v| (&v.name, v.card())))
        });
        let t = Arc::new(t);
        self.trained = Some(t.clone());
        self.generation += 1;
        self.latent.reset();
        self.affordance.reset();
        if !same_streams {
            self.network.reset();
        }
        self.live.clear();
        self.status = Status::Ready;
        if self.settings.rerun {
            let sink = self.settings.rerun_sink.clone();
            self.side(move |t| files::log_rerun(t, &sink));
        }
    }

    /// Draws one frame into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        if self.training() || self.side_job.is_some() {
            ui.ctx().request_repaint_after(self.refresh);
        }
        self.shortcuts(ui.ctx());
        egui::Panel::top("menu").show(ui, |ui| self.menu_bar(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("streams")
            .default_size(260.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.side_panel(ui));
            });
        if self.settings.view == View::Network
            && let Some(t) = self.trained.clone()
        {
            egui::Panel::right("evidence")
                .default_size(240.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical()
                        .show(ui, |ui| self.network.side(ui, &t, self.generation));
                });
        }
        egui::CentralPanel::default().show(ui, |ui| self.central(ui));
        if let Some(d) = &mut self.dialog {
            match d.ui(ui.ctx()) {
                Answer::Open => {}
                Answer::Closed => self.dialog = None,
                Answer::Chosen(purpose, path) => {
                    self.dialog = None;
                    self.chosen(purpose, path);
                }
            }
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        if self.dialog.is_some() {
            return;
        }
        let pressed = |s: &KeyboardShortcut| ctx.input_mut(|i| i.consume_shortcut(s));
        if pressed(&OPEN) {
            self.ask(Purpose::OpenData);
        } else if pressed(&LOAD) {
            self.ask(Purpose::LoadRun);
        } else if pressed(&SAVE) {
            self.ask(Purpose::SaveRun);
        } else if pressed(&EXPORT) {
            self.ask(Purpose::ExportAll);
        } else if pressed(&QUIT) {
            // As closing the window: the host's exit path stores settings and stops the jobs.
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        } else if pressed(&RETRAIN) && !self.training() {
            self.retrain();
        } else if pressed(&CANCEL) && self.training() {
            self.cancel();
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
        }
    }

    fn menu_bar(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            let ctx = ui.ctx().clone();
            let has_run = self.trained.is_some();
            let files_free = !self.busy_with_files();
            ui.menu_button("File", |ui| {
                let item =
                    |ui: &mut egui::Ui, text: &str, s: &KeyboardShortcut, tip: &str, on: bool| {
                        ui.add_enabled(
                            on,
                            egui::Button::new(text).shortcut_text(ctx.format_shortcut(s)),
                        )
                        .on_hover_text(tip)
                        .clicked()
                    };
                if item(
                    ui,
                    "Open data…",
                    &OPEN,
                    "Train on a dataset directory (streams.json + CSV)",
                    true,
                ) {
                    self.ask(Purpose::OpenData);
                }
                if ui
                    .button("Built-in grasp world")
                    .on_hover_text("Train on the synthetic grasp world again")
                    .clicked()
                {
                    self.switch_data(Source::World(Default::default()));
                }
                if item(
                    ui,
                    "Load run…",
                    &LOAD,
                    "Open a run directory written by `latentbn run` or Save run",
                    true,
                ) {
                    self.ask(Purpose::LoadRun);
                }
                if item(
                    ui,
                    "Save run…",
                    &SAVE,
                    "Write model.json and evaluation.json into a directory",
                    has_run && files_free,
                ) {
                    self.ask(Purpose::SaveRun);
                }
                ui.separator();
                if ui
                    .add_enabled(has_run && files_free, egui::Button::new("Export figure…"))
                    .on_hover_text("The figure in view as PNG")
                    .clicked()
                {
                    self.ask(Purpose::ExportFigure);
                }
                if item(
                    ui,
                    "Export all figures…",
                    &EXPORT,
                    "Every figure as PNG, as `latentbn run` writes them",
                    has_run && files_free,
                ) {
                    self.ask(Purpose::ExportAll);
                }
                ui.separator();
                if item(
                    ui,
                    "Quit",
                    &QUIT,
                    "Close the window (training is stopped)",
                    true,
                ) {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            ui.menu_button("Train", |ui| {
                if ui
                    .add_enabled(
                        !self.training(),
                        egui::Button::new("Retrain all")
                            .shortcut_text(ctx.format_shortcut(&RETRAIN)),
                    )
                    .on_hover_text(
                        "Train every stream and the network again with the current settings",
                    )
                    .clicked()
                {
                    self.retrain();
                }
                if ui
                    .add_enabled(
                        self.training(),
                        egui::Button::new("Cancel").shortcut_text(ctx.format_shortcut(&CANCEL)),
                    )
                    .on_hover_text("Stop training (within a second)")
                    .clicked()
                {
                    self.cancel();
                }
            });
            ui.separator();
            let rerun = cfg!(feature = "rerun");
            ui.add_enabled(
                rerun,
                egui::Checkbox::new(&mut self.settings.rerun, "log to rerun"),
            )
            .on_hover_text(if rerun {
                "Log each finished run to the rerun viewer"
            } else {
                "This build has no rerun logging (the `rerun` feature is off)"
            })
            .on_disabled_hover_text("This build has no rerun logging (the `rerun` feature is off)");
            if self.settings.rerun {
                ui.add(
                    egui::TextEdit::singleline(&mut self.settings.rerun_sink).desired_width(140.0),
                )
                .on_hover_text("spawn | save FILE.rrd | connect [ADDR]");
                if ui
                    .add_enabled(has_run && files_free, egui::Button::new("Log now"))
                    .on_hover_text("Log the current run")
                    .clicked()
                {
                    let sink = self.settings.rerun_sink.clone();
                    self.side(move |t| files::log_rerun(t, &sink));
                }
            }
        });
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            match &self.status {
                Status::Training {
                    stage,
                    detail,
                    fraction,
                } => {
                    // A still bar, not a spinner: a spinner asks for a new frame every frame,
                    // which in software rendering takes a core away from training.
                    ui.add(egui::ProgressBar::new(*fraction).desired_width(80.0))
                        .on_hover_text("How far the latest fit is");
                    let text = match detail {
                        Some(d) => format!("training: {stage} · {d}"),
                        None => format!("training: {stage}"),
                    };
                    ui.label(text);
                    if ui
                        .button("Cancel")
                        .on_hover_text("Stop training (within a second; Escape)")
                        .clicked()
                    {
                        self.cancel();
                    }
                }
                Status::Ready => {
                    let ready = ui.label("ready");
                    if let Some(d) = self.took {
                        ready.on_hover_text(format!("the last job took {:.1} s", d.as_secs_f64()));
                    }
                }
                Status::Cancelled => {
                    ui.label("cancelled");
                }
                Status::Failed(m) => {
                    ui.colored_label(ERROR, format!("training failed: {m}"));
                }
            }
            if !self.training()
                && ui
                    .button("Retrain")
                    .on_hover_text("Train everything again with the current settings (Ctrl+R)")
                    .clicked()
            {
                self.retrain();
            }
            if let Some((m, failed)) = &self.message {
                ui.separator();
                if *failed {
                    ui.colored_label(ERROR, m);
                } else {
                    ui.label(m);
                }
            }
            if let Some(t) = &self.trained {
                ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                    ui.label(format!(
                        "{} · {} training rows",
                        t.data_dir.display(),
                        t.model.train_rows
                    ));
                });
            }
        });
    }

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("View");
        for (v, name, tip) in [
            (
                View::Latent,
                "Latent space",
                "A stream's latent space (Fig. 1)",
            ),
            (
                View::Network,
                "Network",
                "The learned network; set evidence on its nodes",
            ),
            (
                View::Confusion,
                "Table I",
                "Task classification: network and baseline",
            ),
            (
                View::Affordance,
                "Affordances",
                "Fig. 2: grasp likelihood per object and task",
            ),
        ] {
            ui.selectable_value(&mut self.settings.view, v, name)
                .on_hover_text(tip);
        }
        if self.settings.view == View::Latent {
            ui.checkbox(&mut self.settings.compare, "with / without prior")
                .on_hover_text(
                    "The stream fitted with and without the separation prior, side by side",
                );
            if let Some(t) = &self.trained {
                let current = self
                    .settings
                    .colour_by
                    .clone()
                    .unwrap_or_else(|| "none".into());
                egui::ComboBox::from_label("colour by")
                    .selected_text(current)
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut self.settings.colour_by, None, "none");
                        for v in &t.states.vars {
                            ui.selectable_value(
                                &mut self.settings.colour_by,
                                Some(v.name.clone()),
                                &v.name,
                            );
                        }
                    })
                    .response
                    .on_hover_text("Colour the points by their state in another stream");
            }
        }
        if let Some(t) = self.trained.clone() {
            ui.separator();
            ui.heading("Question");
            if question::ui(ui, &mut self.settings.config, &t) && !self.training() {
                let retrain = ui
                    .button("retrain")
                    .on_hover_text("Train again with this question (Ctrl+R)");
                if retrain.clicked() {
                    self.retrain();
                }
            }
        }
        ui.separator();
        ui.heading("Streams");
        let busy = self.training();
        let action = streams::ui(
            ui,
            &mut self.settings.config,
            self.trained.as_deref(),
            self.settings.stream.as_deref(),
            &mut self.stream_filter,
            busy,
        );
        match action {
            streams::Action::None => {}
            streams::Action::Select(s) => {
                self.settings.stream = Some(s);
                self.settings.view = View::Latent;
            }
            streams::Action::Retrain(s) => self.retrain_stream(&s),
        }
    }

    fn central(&mut self, ui: &mut egui::Ui) {
        // While training, the shown stream's moving latent space (or the one in training).
        if self.settings.view == View::Latent && self.training() {
            let live = self
                .settings
                .stream
                .as_deref()
                .and_then(|s| self.live_view(s))
                .or_else(|| self.live_stream.as_deref().and_then(|s| self.live_view(s)));
            if let Some(view) = live {
                latent::live(ui, view);
                return;
            }
        }
        let Some(t) = self.trained.clone() else {
            ui.centered_and_justified(|ui| {
                ui.label("The latent spaces appear as training goes.");
            });
            return;
        };
        match self.settings.view {
            View::Latent => {
                let Some(s) = self
                    .settings
                    .stream
                    .as_deref()
                    .and_then(|n| t.model.stream(n).ok())
                else {
                    return;
                };
                let colour = self.settings.colour_by.clone();
                self.latent.ui(
                    ui,
                    &t,
                    self.generation,
                    s,
                    colour.as_deref(),
                    self.settings.compare,
                );
            }
            View::Network => self.network.ui(ui, &t, self.generation),
            View::Confusion => results::confusion_ui(ui, &t),
            View::Affordance => self.affordance.ui(ui, &t),
        }
    }
}

impl Drop for Explorer {
    /// Closing the window cancels training; the worker ends on its own.
    fn drop(&mut self) {
        self.cancel();
    }
}
