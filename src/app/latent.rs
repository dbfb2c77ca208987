//! The latent view: a stream's latent figure with zoom (scroll), pan (drag), reset
//! (double-click), hover for a training row's object and states, colour by any stream, and
//! with/without the prior side by side. While a stream trains, its moving latent space.

use super::job::Trained;
use crate::figures::latent::{self, LatentView, Window};
use crate::gplvm::Posterior;
use egui::{Rect, Sense, Ui};
use std::collections::HashMap;

/// Pixels within which the pointer picks a point.
const PICK: f32 = 6.0;
/// Side of the variance grid.
const GRID: usize = 100;

/// The panel's state: views by (stream, with prior), the window shown by each side.
#[derive(Default)]
pub struct LatentPanel {
    views: HashMap<(usize, bool), LatentView>,
    windows: HashMap<(usize, bool), Window>,
    /// Where each side was last drawn.
    rects: HashMap<(usize, bool), Rect>,
    /// What the views were made for: the run's generation and the colouring stream.
    made_for: Option<(u64, Option<String>)>,
    /// The GP posteriors of the streams' fits without the prior, built once per run.
    without: HashMap<usize, Posterior>,
}

impl LatentPanel {
    /// Forgets the views (a new run, another colouring).
    pub fn reset(&mut self) {
        self.views.clear();
        self.windows.clear();
        self.rects.clear();
        self.without.clear();
        self.made_for = None;
    }

    /// The window a side shows (for tests: zoom changes it).
    pub fn window(&self, stream: usize, with_prior: bool) -> Option<Window> {
        self.windows.get(&(stream, with_prior)).copied()
    }

    /// Where training row `i` of a side was last drawn on screen.
    pub fn point_on_screen(&self, stream: usize, with_prior: bool, i: usize) -> Option<egui::Pos2> {
        let key = (stream, with_prior);
        let (view, rect, window) = (
            self.views.get(&key)?,
            self.rects.get(&key)?,
            self.windows.get(&key)?,
        );
        let axes = latent::plot_area(*rect, view, *window);
        let v = view.points.get(i)?;
        Some(axes.to_screen(v[0], v[1]))
    }

    /// The plot area of a side as last drawn (where a test or a bench points).
    pub fn plot_rect(&self, stream: usize, with_prior: bool) -> Option<Rect> {
        let key = (stream, with_prior);
        let (view, rect, window) = (
            self.views.get(&key)?,
            self.rects.get(&key)?,
            self.windows.get(&key)?,
        );
        Some(latent::plot_area(*rect, view, *window).rect)
    }

    /// The view of a side, once drawn.
    pub fn view(&self, stream: usize, with_prior: bool) -> Option<&LatentView> {
        self.views.get(&(stream, with_prior))
    }

    /// Draws the trained stream `s` (both sides when `compare`) into the panel.
    pub fn ui(
        &mut self,
        ui: &mut Ui,
        t: &Trained,
        generation: u64,
        s: usize,
        colour_by: Option<&str>,
        compare: bool,
    ) {
        let key = (generation, colour_by.map(str::to_string));
        if self.made_for.as_ref() != Some(&key) {
            self.reset();
            self.made_for = Some(key);
        }
        let rect = ui.available_rect_before_wrap();
        let has_without = t.model.models[s]
            .as_ref()
            .is_some_and(|m| m.without_prior_model.is_some());
        if compare && has_without {
            let (l, r) = rect.split_left_right_at_fraction(0.5);
            self.side(ui, t, s, true, colour_by, l);
            self.side(ui, t, s, false, colour_by, r);
        } else if compare && !t.complete {
            // The retrained stream's fit without the prior follows the run at a glance.
            let (l, r) = rect.split_left_right_at_fraction(0.5);
            self.side(ui, t, s, true, colour_by, l);
            ui.painter_at(r).text(
                r.center(),
                egui::Align2::CENTER_CENTER,
                format!("The fit without the prior is {}", super::job::IN_BACKGROUND),
                egui::FontId::proportional(14.0),
                ui.visuals().text_color(),
            );
        } else {
            self.side(ui, t, s, true, colour_by, rect);
        }
    }

    fn side(
        &mut self,
        ui: &mut Ui,
        t: &Trained,
        s: usize,
        with_prior: bool,
        colour_by: Option<&str>,
        rect: Rect,
    ) {
        let key = (s, with_prior);
        self.rects.insert(key, rect);
        let response = ui.interact(
            rect,
            ui.scope_id().with(("latent", s, with_prior)),
            Sense::click_and_drag(),
        );
        if !self.views.contains_key(&key) {
            match make_view(t, s, with_prior, colour_by, None, &mut self.without) {
                Ok(v) => {
                    self.windows.insert(key, (v.x, v.y));
                    self.views.insert(key, v);
                }
                Err(e) => {
                    ui.painter_at(rect).text(
                        rect.center(),
                        egui::Align2::CENTER_CENTER,
                        e,
                        egui::FontId::proportional(14.0),
                        ui.visuals().error_fg_color,
                    );
                    return;
                }
            }
        }
        let view = &self.views[&key];
        let mut window = self.windows[&key];
        let axes = latent::plot_area(rect, view, window);
        // Zoom around the pointer, pan by dragging, reset by double-clicking.
        let mut moved = false;
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0
                && let Some(at) = response.hover_pos().filter(|p| axes.rect.contains(*p))
            {
                let centre = latent::to_latent(&axes, at);
                let f = (-scroll as f64 / 200.0).exp();
                window = (
                    scale_about(window.0, centre[0], f),
                    scale_about(window.1, centre[1], f),
                );
                moved = true;
            }
        }
        if response.dragged() {
            let d = response.drag_delta();
            let (w, h) = (axes.rect.width() as f64, axes.rect.height() as f64);
            let dx = -(d.x as f64) / w * (window.0.1 - window.0.0);
            let dy = d.y as f64 / h * (window.1.1 - window.1.0);
            window = (
                (window.0.0 + dx, window.0.1 + dx),
                (window.1.0 + dy, window.1.1 + dy),
            );
            moved = true;
        }
        if response.double_clicked() {
            window = view.data_window();
            moved = true;
        }
        if moved {
            self.windows.insert(key, window);
            ui.ctx().request_repaint();
        } else if window != (view.x, view.y) && !response.dragged() {
            // The pointer is still: the background follows the window (one GP prediction).
            if let Ok(v) = make_view(t, s, with_prior, colour_by, Some(window), &mut self.without) {
                self.views.insert(key, v);
            }
        }
        let view = &self.views[&key];
        let painter = ui.painter_at(rect);
        latent::paint_window(ui.ctx(), &painter, rect, view, window);
        if let Some(p) = response.hover_pos() {
            let axes = latent::plot_area(rect, view, window);
            if let Some(i) = view.nearest(&axes, p, PICK) {
                response.on_hover_ui_at_pointer(|ui| row_tooltip(ui, t, i));
            }
        }
    }
}

/// Scales the range `r` by `f` about `c`.
fn scale_about(r: (f64, f64), c: f64, f: f64) -> (f64, f64) {
    (c + (r.0 - c) * f, c + (r.1 - c) * f)
}

/// The latent view of stream `s` (with or without the prior), coloured by `colour_by`.
fn make_view(
    t: &Trained,
    s: usize,
    with_prior: bool,
    colour_by: Option<&str>,
    window: Option<Window>,
    without: &mut HashMap<usize, Posterior>,
) -> Result<LatentView, String> {
    let (gplvm, title) = t
        .run()
        .latent_model(s, with_prior)
        .map_err(|e| e.to_string())?;
    // The fit with the prior has its posterior in the model (its Ψ statistics cost a pass over
    // every row: at 10⁶ rows, half a second a zoom); the comparison fit's is built once.
    let post = if with_prior {
        t.model.gp_posterior(s).map_err(|e| e.to_string())?
    } else {
        match without.entry(s) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(gplvm.posterior().map_err(|e| e.to_string())?)
            }
        }
    };
    let view = LatentView::in_window(gplvm, post, &title, GRID, window);
    Ok(
        match colour_by.and_then(|c| t.states.vars.iter().position(|v| v.name == c)) {
            Some(c) => view.coloured(t.states.columns[c].clone(), t.states.vars[c].states.clone()),
            None => view,
        },
    )
}

/// A training row: its dataset row, object and state in every stream.
fn row_tooltip(ui: &mut Ui, t: &Trained, i: usize) {
    let row = t.rows[i];
    let object = t
        .data
        .row_objects
        .as_ref()
        .and_then(|o| t.data.manifest.objects.get(o[row]))
        .map_or(String::new(), |o| format!(" · {} ({})", o.name, o.class));
    ui.strong(format!("row {row}{object}"));
    egui::Grid::new("row-states").num_columns(2).show(ui, |ui| {
        for (v, col) in t.states.vars.iter().zip(&t.states.columns) {
            ui.label(&v.name);
            ui.label(&v.states[col[i] as usize]);
            ui.end_row();
        }
    });
}

/// The moving latent space of a stream still training.
pub fn live(ui: &mut Ui, view: &LatentView) {
    let rect = ui.available_rect_before_wrap();
    let painter = ui.painter_at(rect);
    latent::paint(ui.ctx(), &painter, rect, view);
}
