//! One frame of the explorer: the menu bar, the status bar, the streams panel, the central
//! view and the keyboard shortcuts, drawn from the [`Explorer`]'s state.

use super::files::{self, Answer, Purpose};
use super::{ERROR, Explorer, Source, Status, View, job, latent, question, results, streams};
use egui::{Key, KeyboardShortcut, Modifiers};
use std::time::Duration;

const OPEN: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
const LOAD: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::L);
const SAVE: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
const EXPORT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::E);
const RETRAIN: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::R);
const QUIT: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Q);
const CANCEL: KeyboardShortcut = KeyboardShortcut::new(Modifiers::NONE, Key::Escape);

impl Explorer {
    /// Draws one frame into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.poll();
        let sweeping = self.sweep.as_ref().is_some_and(|s| s.running());
        if self.working() || self.side_job.is_some() || sweeping {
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
        // As the menu: saving and exporting wait for a complete run.
        let files = self.trained.as_ref().is_some_and(|t| t.complete) && !self.busy_with_files();
        if pressed(&OPEN) {
            self.ask(Purpose::OpenData);
        } else if pressed(&LOAD) {
            self.ask(Purpose::LoadRun);
        } else if pressed(&SAVE) {
            if files {
                self.ask(Purpose::SaveRun);
            }
        } else if pressed(&EXPORT) {
            if files {
                self.ask(Purpose::ExportAll);
            }
        } else if pressed(&QUIT) {
            // As closing the window: the host's exit path stores settings and stops the jobs.
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        } else if pressed(&RETRAIN) && !self.training() {
            self.retrain();
        } else if pressed(&CANCEL) && self.training() {
            self.cancel();
        }
    }

    fn menu_bar(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            let ctx = ui.ctx().clone();
            // Saving and exporting wait for the run to be complete (its comparisons, Fig. 2).
            let has_run = self.trained.as_ref().is_some_and(|t| t.complete);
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
                    // A load's stages say so themselves ("loading …").
                    let doing = if stage.starts_with(job::LOADING) {
                        ""
                    } else {
                        "training: "
                    };
                    let text = match detail {
                        Some(d) => format!("{doing}{stage} · {d}"),
                        None => format!("{doing}{stage}"),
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
                    let text = if self.completing() {
                        "ready · computing the comparisons and Fig. 2 in the background"
                    } else {
                        "ready"
                    };
                    let ready = ui.label(text);
                    let took = |d: Duration| format!("{:.1} s", d.as_secs_f64());
                    match (self.took, self.completed) {
                        (Some(r), Some(c)) if !self.completing() => {
                            ready.on_hover_text(format!(
                                "the last job was ready after {}, complete after {}",
                                took(r),
                                took(c)
                            ));
                        }
                        (Some(r), _) => {
                            ready.on_hover_text(format!("ready after {}", took(r)));
                        }
                        _ => {}
                    }
                }
                Status::Cancelled => {
                    ui.label("cancelled");
                }
                Status::Failed(m) => {
                    ui.colored_label(ERROR, format!("failed: {m}"));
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
                "The question's target classified by the network and a baseline, and the \
                 discretisers under the same search",
            ),
            (
                View::Affordance,
                "Affordances",
                "Fig. 2: grasp likelihood per object and task",
            ),
            (
                View::Sweep,
                "M sweep",
                "A stream at each M side by side (Sweep M in the streams panel); click one to \
                 take it",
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
        let so_far = self.streams_so_far();
        let action = streams::ui(
            ui,
            &mut self.settings.config,
            self.trained.as_deref(),
            self.settings.stream.as_deref(),
            &mut self.stream_filter,
            busy,
            &so_far,
        );
        match action {
            streams::Action::None => {}
            streams::Action::Select(s) => {
                self.settings.stream = Some(s);
                self.settings.view = View::Latent;
            }
            streams::Action::Retrain(s) => self.retrain_stream(&s),
            streams::Action::Sweep(s) => self.sweep_stream(&s),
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
            View::Sweep => {
                let taken = match &mut self.sweep {
                    Some(s) => s.ui(ui),
                    None => {
                        ui.centered_and_justified(|ui| {
                            ui.label(
                                "Pick a stream and press Sweep M in the streams panel: it is \
                                 fitted at each M, side by side here.",
                            );
                        });
                        None
                    }
                };
                if let Some(m) = taken {
                    self.take_swept(m);
                }
            }
        }
    }
}
