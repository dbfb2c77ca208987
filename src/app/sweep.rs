//! The explorer's M sweep: the selected stream retrained warm at each M of
//! [`DEFAULT_MS`](crate::pipeline::sweep::DEFAULT_MS) on a worker of its own, the latent spaces
//! side by side as they come (the *M sweep* view, [`crate::figures::sweep`]), each with its
//! numbers; clicking one takes it: its run becomes the explorer's (completed in the background
//! as a retrain is) and the stream's M is set to it.

use super::job::Trained;
use crate::figures::sweep::{SweepCell, cell, cell_of, layout, paint_cell};
use crate::pipeline::PipelineModel;
use crate::pipeline::sweep::{DEFAULT_MS, SweepPoint, feasible, sweep_point};
use crate::pipeline::worker::{Report, Worker};
use egui::{Sense, Ui};
use std::ops::ControlFlow;
use std::sync::Arc;

/// One M done: its run and its cell.
pub struct Done {
    pub m: usize,
    pub model: Arc<PipelineModel>,
    pub cell: SweepCell,
}

impl std::fmt::Debug for Done {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Done(M = {})", self.m)
    }
}

/// A sweep of one stream, running or finished.
pub struct Sweep {
    pub stream: String,
    pub ms: Vec<usize>,
    pub done: Vec<Done>,
    /// Why it stopped early, when it did.
    pub failed: Option<String>,
    worker: Option<Worker<Box<Done>, ()>>,
}

impl Sweep {
    /// Starts sweeping `stream` of the run `t` with the explorer's configuration.
    pub fn start(t: Arc<Trained>, config: crate::pipeline::PipelineConfig, stream: &str) -> Sweep {
        let s = t.model.stream(stream).ok();
        let rows = s
            .and_then(|s| t.model.models[s].as_ref())
            .map_or(0, |m| m.gplvm.fitted_rows());
        let ms = feasible(&DEFAULT_MS, rows);
        let name = stream.to_string();
        let todo = ms.clone();
        let worker = Worker::spawn(move |ctx| {
            let s = t.model.stream(&name).map_err(|e| e.to_string())?;
            let go = |_: crate::pipeline::Event<'_>| ctx.flow();
            let go_on = || !ctx.cancelled();
            for m in todo {
                let p: SweepPoint = sweep_point(&t.data, &config, &t.model, &name, m, &go, &go_on)
                    .map_err(|e| e.to_string())?;
                let cell = cell_of(&p, s, Some(&*t.data)).map_err(|e| e.to_string())?;
                let done = Done {
                    m,
                    model: Arc::new(p.model),
                    cell,
                };
                if ctx.send(Box::new(done)) == ControlFlow::Break(()) {
                    break;
                }
            }
            Ok(())
        });
        Sweep {
            stream: stream.to_string(),
            ms,
            done: Vec::new(),
            failed: None,
            worker: Some(worker),
        }
    }

    /// Takes the worker's reports without blocking.
    pub fn poll(&mut self) {
        while let Some(r) = self.worker.as_ref().and_then(Worker::poll) {
            match r {
                Report::Event(d) => self.done.push(*d),
                Report::Done(()) | Report::Cancelled => self.worker = None,
                Report::Failed(m) => {
                    self.failed = Some(m);
                    self.worker = None;
                }
            }
        }
    }

    /// Whether it is still fitting.
    pub fn running(&self) -> bool {
        self.worker.is_some()
    }

    /// Stops it (at the next optimiser step of the fit in progress).
    pub fn cancel(&self) {
        if let Some(w) = &self.worker {
            w.cancel();
        }
    }

    /// Cancels and waits up to `timeout` for the worker to end; whether it did.
    pub fn stop(&mut self, timeout: std::time::Duration) -> bool {
        self.worker.take().is_none_or(|mut w| w.stop(timeout))
    }

    /// Draws the grid; the M clicked, to take.
    pub fn ui(&mut self, ui: &mut Ui) -> Option<usize> {
        let mut taken = None;
        let rect = ui.available_rect_before_wrap();
        let (columns, rows) = layout(self.ms.len(), rect.aspect_ratio());
        let painter = ui.painter_at(rect);
        for (i, &m) in self.ms.iter().enumerate() {
            let at = cell(rect, columns, rows, i);
            match self.done.iter().find(|d| d.m == m) {
                Some(d) => {
                    paint_cell(ui.ctx(), &painter, at, &d.cell);
                    let r = ui
                        .interact(at, ui.scope_id().with(("sweep", m)), Sense::click())
                        .on_hover_text(format!("Take M = {m}: this run becomes the explorer's"));
                    if r.hovered() {
                        painter.rect_stroke(
                            at,
                            2.0,
                            egui::Stroke::new(2.0, crate::figures::plot::CROSS),
                            egui::StrokeKind::Inside,
                        );
                    }
                    if r.clicked() {
                        taken = Some(m);
                    }
                }
                None => {
                    let text = match (&self.failed, self.running()) {
                        (Some(f), _) => format!("M = {m}: not fitted ({f})"),
                        (None, true) => format!("M = {m}: fitting…"),
                        (None, false) => format!("M = {m}: stopped"),
                    };
                    painter.text(
                        at.center(),
                        egui::Align2::CENTER_CENTER,
                        text,
                        egui::FontId::proportional(14.0),
                        ui.visuals().text_color(),
                    );
                }
            }
        }
        ui.allocate_rect(rect, Sense::hover());
        taken
    }
}
