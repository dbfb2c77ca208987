//! The interactive explorer's UI, with no eframe in it (as `egui_demo_lib` is to
//! `egui_demo_app`): one [`Explorer`] drawn into any `egui::Ui`, so egui_kittest drives it
//! headless and the eframe shell (`latentbn app`) only hosts it.
//!
//! Training runs on a [`Worker`] thread: the UI polls its reports every frame (never blocks),
//! shows the stage and the current bound, can cancel, and shows a failure as a message.

use crate::dataset::Dataset;
use crate::figures::{self, latent};
use crate::grasp::{WorldConfig, generate};
use crate::pipeline::worker::{Report, Worker};
use crate::pipeline::{Evaluation, Event, PipelineConfig, PipelineModel, evaluate, train};
use std::time::Duration;

/// What the worker sends while training.
#[derive(Clone, Debug, PartialEq)]
pub enum Progress {
    Stage(String),
    Iteration {
        stream: String,
        iter: usize,
        max: usize,
        elbo: f64,
    },
}

/// A finished run.
pub struct Trained {
    pub model: PipelineModel,
    pub evaluation: Evaluation,
    pub data: Dataset,
}

/// Where the explorer stands.
pub enum Status {
    Training {
        stage: String,
        last: Option<(String, usize, usize, f64)>,
    },
    Ready,
    Cancelled,
    Failed(String),
}

/// The views of the central area.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    Latent,
    Network,
    Confusion,
}

/// The explorer: data, training, views.
pub struct Explorer {
    pub world: WorldConfig,
    pub config: PipelineConfig,
    pub status: Status,
    pub trained: Option<Trained>,
    pub view: View,
    pub stream: Option<String>,
    /// Frames drawn (a responsiveness counter for tests and the frame-time benchmark).
    pub frames: u64,
    worker: Option<Worker<Progress, Trained>>,
    /// Views computed from the trained run, kept until it changes (the latent view is a GP
    /// prediction on a 100 × 100 grid, the graph a layered layout: not per-frame work).
    latent_cache: Option<(usize, latent::LatentView)>,
    graph_cache: Option<figures::graph::GraphView>,
}

impl Explorer {
    /// Starts training at once on the built-in grasp world (`world`) with `config`.
    pub fn new(world: WorldConfig, config: PipelineConfig) -> Explorer {
        let mut e = Explorer {
            world,
            config,
            status: Status::Ready,
            trained: None,
            view: View::Latent,
            stream: None,
            frames: 0,
            worker: None,
            latent_cache: None,
            graph_cache: None,
        };
        e.retrain();
        e
    }

    /// (Re)starts training in the background.
    pub fn retrain(&mut self) {
        if let Some(mut w) = self.worker.take() {
            w.stop(Duration::from_secs(1));
        }
        let (world, config) = (self.world.clone(), self.config.clone());
        self.status = Status::Training {
            stage: "grasp world".into(),
            last: None,
        };
        self.worker = Some(Worker::spawn(move |ctx| {
            let _ = ctx.send(Progress::Stage("grasp world".into()));
            let data = generate(&world, &|_, _| {})
                .map_err(|e| e.to_string())?
                .dataset;
            let model = train(&data, &config, &|e| match e {
                Event::Stage(s) => ctx.send(Progress::Stage(s.into())),
                Event::Iteration {
                    stream,
                    iter,
                    max,
                    elbo,
                } => ctx.send(Progress::Iteration {
                    stream: stream.into(),
                    iter,
                    max,
                    elbo,
                }),
                Event::StreamDone { .. } => ctx.flow(),
            })
            .map_err(|e| e.to_string())?;
            let _ = ctx.send(Progress::Stage("evaluation".into()));
            let evaluation = evaluate(&model, &data).map_err(|e| e.to_string())?;
            Ok(Trained {
                model,
                evaluation,
                data,
            })
        }));
    }

    /// Asks the worker to stop (it reports `Cancelled` within a second).
    pub fn cancel(&mut self) {
        if let Some(w) = &self.worker {
            w.cancel();
        }
    }

    /// Whether training is running.
    pub fn training(&self) -> bool {
        matches!(self.status, Status::Training { .. })
    }

    /// Takes the worker's reports without blocking.
    pub fn poll(&mut self) {
        let Some(w) = &self.worker else { return };
        while let Some(r) = w.poll() {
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
                }) => {
                    if let Status::Training { last, .. } = &mut self.status {
                        *last = Some((stream, iter, max, elbo));
                    }
                }
                Report::Done(t) => {
                    self.stream = self.stream.take().or_else(|| {
                        figures::Run {
                            model: &t.model,
                            evaluation: &t.evaluation,
                            data: None,
                        }
                        .continuous_streams()
                        .first()
                        .map(|s| s.to_string())
                    });
                    self.trained = Some(t);
                    self.latent_cache = None;
                    self.graph_cache = None;
                    self.status = Status::Ready;
                }
                Report::Failed(m) => self.status = Status::Failed(m),
                Report::Cancelled => self.status = Status::Cancelled,
            }
        }
    }

    /// Draws one frame into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.frames += 1;
        self.poll();
        if self.training() {
            ui.ctx().request_repaint_after(Duration::from_millis(50));
        }
        egui::Panel::top("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("streams").show(ui, |ui| self.side(ui));
        egui::CentralPanel::default().show(ui, |ui| self.central(ui));
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("latentbn");
            ui.separator();
            match &self.status {
                Status::Training { stage, last } => {
                    ui.spinner();
                    let text = match last {
                        Some((s, i, m, b)) => {
                            format!("training: {stage} · {s} iteration {i}/{m} · bound {b:.1}")
                        }
                        None => format!("training: {stage}"),
                    };
                    ui.label(text);
                    if ui
                        .button("Cancel")
                        .on_hover_text("Stop training (within a second)")
                        .clicked()
                    {
                        self.cancel();
                    }
                }
                Status::Ready => {
                    ui.label("ready");
                    if ui
                        .button("Retrain")
                        .on_hover_text("Train again with the current settings")
                        .clicked()
                    {
                        self.retrain();
                    }
                }
                Status::Cancelled => {
                    ui.label("cancelled");
                    if ui
                        .button("Retrain")
                        .on_hover_text("Start training again")
                        .clicked()
                    {
                        self.retrain();
                    }
                }
                Status::Failed(m) => {
                    ui.colored_label(
                        egui::Color32::from_rgb(200, 30, 30),
                        format!("training failed: {m}"),
                    );
                    if ui.button("Retrain").on_hover_text("Try again").clicked() {
                        self.retrain();
                    }
                }
            }
        });
    }

    fn side(&mut self, ui: &mut egui::Ui) {
        ui.heading("View");
        for (v, name) in [
            (View::Latent, "Latent space"),
            (View::Network, "Network"),
            (View::Confusion, "Table I"),
        ] {
            ui.selectable_value(&mut self.view, v, name);
        }
        ui.separator();
        ui.heading("Streams");
        let names: Vec<String> = match &self.trained {
            Some(t) => figures::Run {
                model: &t.model,
                evaluation: &t.evaluation,
                data: None,
            }
            .continuous_streams()
            .iter()
            .map(|s| s.to_string())
            .collect(),
            None => Vec::new(),
        };
        for n in names {
            let selected = self.stream.as_deref() == Some(n.as_str());
            if ui
                .selectable_label(selected, &n)
                .on_hover_text("Show this stream's latent space")
                .clicked()
            {
                self.stream = Some(n);
                self.view = View::Latent;
            }
        }
    }

    fn central(&mut self, ui: &mut egui::Ui) {
        let Some(t) = &self.trained else {
            ui.centered_and_justified(|ui| {
                ui.label("The latent spaces appear when the first training finishes.");
            });
            return;
        };
        let rect = ui.available_rect_before_wrap();
        let painter = ui.painter_at(rect);
        match self.view {
            View::Latent => {
                let Some(s) = self.stream.as_deref().and_then(|n| t.model.stream(n).ok()) else {
                    return;
                };
                if self.latent_cache.as_ref().is_none_or(|(k, _)| *k != s) {
                    let run = figures::Run {
                        model: &t.model,
                        evaluation: &t.evaluation,
                        data: None,
                    };
                    self.latent_cache = run.latent_view(s, true).ok().map(|v| (s, v));
                }
                if let Some((_, view)) = &self.latent_cache {
                    latent::paint(ui.ctx(), &painter, rect, view);
                }
            }
            View::Network => {
                let view = self.graph_cache.get_or_insert_with(|| {
                    let groups: Vec<String> =
                        t.model.streams.iter().map(|s| s.group.clone()).collect();
                    figures::graph::GraphView::new(&t.model.network, &groups, "learned network")
                });
                figures::graph::paint(&painter, rect, view);
            }
            View::Confusion => {
                if let Some(c) = &t.evaluation.classification {
                    let view = figures::confusion::ConfusionView {
                        title: format!("argmax p({} | {})", c.target, c.evidence.join(", ")),
                        classes: c.classes.clone(),
                        counts: c.network.counts.clone(),
                    };
                    figures::confusion::paint(&painter, rect, &view);
                }
            }
        }
    }
}

impl Drop for Explorer {
    /// Closing the window cancels training; the worker ends on its own.
    fn drop(&mut self) {
        self.cancel();
    }
}
