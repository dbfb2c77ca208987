//! File work: the path dialogs (open a data directory, load or save a run, export figures)
//! and the side jobs that write files or log to rerun in the background, each ending in a
//! one-line message for the status bar.

use super::job::Trained;
use crate::figures::headless::{Headless, save_png};
use crate::figures::{self, Figure};
use crate::pipeline::RunDir;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a path dialog is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    OpenData,
    LoadRun,
    SaveRun,
    ExportFigure,
    ExportAll,
}

impl Purpose {
    pub fn title(self) -> &'static str {
        match self {
            Purpose::OpenData => "Open a data directory (streams.json + CSV)",
            Purpose::LoadRun => "Load a run directory (model.json + evaluation.json)",
            Purpose::SaveRun => "Save the run into a directory",
            Purpose::ExportFigure => "Export the current figure (PNG) into a directory",
            Purpose::ExportAll => "Export every figure (PNG) into a directory",
        }
    }

    fn verb(self) -> &'static str {
        match self {
            Purpose::OpenData => "Open and train",
            Purpose::LoadRun => "Load",
            Purpose::SaveRun => "Save",
            Purpose::ExportFigure | Purpose::ExportAll => "Export",
        }
    }
}

/// An open path dialog.
pub struct Dialog {
    pub purpose: Purpose,
    pub path: String,
}

/// What the dialog answered.
pub enum Answer {
    Open,
    Chosen(Purpose, PathBuf),
    Closed,
}

impl Dialog {
    /// A modal with a path field; Enter or the button confirms, Escape closes.
    pub fn ui(&mut self, ctx: &egui::Context) -> Answer {
        let mut answer = Answer::Open;
        let modal = egui::Modal::new(egui::Id::unique("path-dialog")).show(ctx, |ui| {
            ui.heading(self.purpose.title());
            let edit = ui.add(
                egui::TextEdit::singleline(&mut self.path)
                    .desired_width(420.0)
                    .hint_text("a directory"),
            );
            edit.request_focus();
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            ui.horizontal(|ui| {
                if ui
                    .button(self.purpose.verb())
                    .on_hover_text("Use this directory")
                    .clicked()
                    || enter
                {
                    answer = Answer::Chosen(self.purpose, PathBuf::from(self.path.trim()));
                }
                if ui
                    .button("Close")
                    .on_hover_text("Do nothing (Escape)")
                    .clicked()
                {
                    answer = Answer::Closed;
                }
            });
        });
        if modal.should_close() && matches!(answer, Answer::Open) {
            answer = Answer::Closed;
        }
        answer
    }
}

/// Writes the run into `dir` (model.json, evaluation.json, run.json naming its data and, for
/// the built-in world, the data beside them so the directory is complete).
pub fn save_run(t: &Trained, dir: &Path, copy_data: bool) -> Result<String, String> {
    RunDir::save(dir, &t.model, &t.evaluation)
        .and_then(|()| RunDir::record_data(dir, &t.data_dir, &t.data.manifest.split))
        .map_err(|e| format!("{}: cannot write: {e}", dir.display()))?;
    let data = dir.join("data");
    if copy_data && data != t.data_dir {
        crate::fsutil::copy_dir(&t.data_dir, &data)
            .map_err(|e| format!("{}: cannot write: {e}", data.display()))?;
    }
    Ok(format!("run saved to {}", dir.display()))
}

/// Exports `figure` (for `stream`), or every figure when `figure` is `None`, into `dir`.
pub fn export(
    t: &Trained,
    figure: Option<Figure>,
    stream: Option<&str>,
    dir: &Path,
) -> Result<String, String> {
    let mut h = Headless::new().map_err(|e| e.to_string())?;
    let run = t.run();
    match figure {
        None => {
            let written = figures::export_all(&mut h, &run, dir).map_err(|e| e.to_string())?;
            Ok(format!(
                "{} figures written to {}",
                written.len(),
                dir.display()
            ))
        }
        Some(f) => {
            let image = figures::render(&mut h, &run, f, stream, f.size_for(&run))
                .map_err(|e| e.to_string())?;
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
            let name = match (f, stream) {
                (Figure::Latent | Figure::LatentCompare, Some(s)) => {
                    format!("{}-{s}.png", f.name())
                }
                _ => format!("{}.png", f.name()),
            };
            let path = dir.join(name);
            save_png(&image, &path).map_err(|e| e.to_string())?;
            Ok(format!("written {}", path.display()))
        }
    }
}

/// Logs the run to rerun (`sink`: `spawn`, `save FILE.rrd`, `connect [ADDR]`).
#[cfg(feature = "rerun")]
pub fn log_rerun(t: &Arc<Trained>, sink: &str) -> Result<String, String> {
    let words: Vec<String> = sink.split_whitespace().map(str::to_string).collect();
    let sink = crate::rerun_log::Sink::parse(&words)?;
    let logger = crate::rerun_log::Logger::open(&sink).map_err(|e| e.to_string())?;
    logger.run(&t.run()).map_err(|e| e.to_string())?;
    logger.flush().map_err(|e| e.to_string())?;
    Ok("logged to rerun".into())
}

/// Without the `rerun` feature there is nothing to log to.
#[cfg(not(feature = "rerun"))]
pub fn log_rerun(_t: &Arc<Trained>, _sink: &str) -> Result<String, String> {
    Err("this build has no rerun logging (built without the `rerun` feature)".into())
}
