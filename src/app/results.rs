//! The results: Table I (the network's and the baseline's confusion matrices) with the
//! discretisers under the same search below it, and Fig. 2 (the affordance grid); a clicked
//! cell opens in a 3D view with an orbit camera (drag to rotate, scroll to zoom) and a task
//! selector.

use super::job::Trained;
use crate::figures::affordance::render_cell;
use crate::figures::confusion::{self, ConfusionView};
use crate::figures::headless::Headless;
use crate::figures::render3d::{Orbit, Renderer3d};
use crate::pipeline::discretisers::DiscretiserResult;
use egui::{ColorImage, Sense, TextureHandle, TextureOptions, Ui, WidgetInfo};

/// Side of the 3D view's image, pixels.
const ORBIT_SIZE: u32 = 512;

/// Height of one row of the discretisers' table, points.
const ROW_HEIGHT: f32 = 20.0;

/// Table I, and below it the discretisers under the same search: whether the model's states
/// do better on this data than naive ones (the report's table, with its McNemar p).
pub fn confusion_ui(ui: &mut Ui, t: &Trained) {
    let rows = &t.evaluation.discretisers;
    let table = if rows.is_empty() {
        0.0
    } else {
        ROW_HEIGHT * (rows.len() + 3) as f32
    };
    match &t.evaluation.classification {
        Some(c) => {
            let views = ConfusionView::table_one(c, t.model.config.evaluate.neighbours);
            let mut rect = ui.available_rect_before_wrap();
            rect.max.y = (rect.max.y - table).max(rect.min.y + 200.0);
            confusion::paint_pair(&ui.painter_at(rect), rect, &views);
            ui.allocate_rect(rect, Sense::hover());
        }
        None => {
            ui.label("This run has no classification (no test split or no target stream).");
        }
    }
    if !t.complete && t.model.config.evaluate.discretisers {
        ui.label(format!(
            "The discretisers under the same search are {}.",
            super::job::IN_BACKGROUND
        ));
    }
    discretisers_ui(ui, rows);
}

/// The report's *Discretisers under the same search*, K as a range over the streams.
fn discretisers_ui(ui: &mut Ui, rows: &[DiscretiserResult]) {
    if rows.is_empty() {
        return;
    }
    ui.strong("Discretisers under the same search")
        .on_hover_text(
            "Each rule's states put through the model's search; test rows. McNemar p below \
             0.05: the rule's accuracy differs from the model's by more than this test set \
             allows. Where a naive rule does better, [states] rule = \"kmeans\" or \
             \"quantile\" makes it the run's own states.",
        );
    // The columns that apply to this run: SHD and skeleton with a declared structure,
    // accuracy and McNemar with a question.
    let structure = rows[0].shd.is_some();
    let question = rows[0].accuracy.is_some();
    let shown: Vec<usize> = (0..DiscretiserResult::COLUMNS.len())
        .filter(|&i| match i {
            3 | 4 => structure,
            5..=7 => question,
            _ => true,
        })
        .collect();
    egui::Grid::new("discretisers")
        .striped(true)
        .min_row_height(ROW_HEIGHT)
        .show(ui, |ui| {
            for &i in &shown {
                ui.strong(DiscretiserResult::COLUMNS[i]);
            }
            ui.end_row();
            for r in rows {
                let cells = r.cells(false);
                for &i in &shown {
                    ui.label(&cells[i]);
                }
                ui.end_row();
            }
        });
}

/// The 3D view of one affordance cell.
struct Orbiting {
    object: usize,
    task: usize,
    orbit: Orbit,
    image: Option<TextureHandle>,
}

/// Fig. 2 and its 3D view.
#[derive(Default)]
pub struct AffordancePanel {
    orbiting: Option<Orbiting>,
    /// The 3D device and renderer, opened the first time a cell is.
    device: Option<Result<(Headless, Renderer3d), String>>,
}

impl AffordancePanel {
    pub fn reset(&mut self) {
        self.orbiting = None;
    }

    /// Whether a cell is open in 3D, and which (object row, task).
    pub fn open_cell(&self) -> Option<(usize, usize)> {
        self.orbiting.as_ref().map(|o| (o.object, o.task))
    }

    pub fn ui(&mut self, ui: &mut Ui, t: &Trained) {
        let view = match &t.affordance {
            Ok(v) => v,
            Err(e) => {
                ui.label(format!("No affordance figure: {e}"));
                return;
            }
        };
        if self.orbiting.is_some() {
            self.orbit_ui(ui, t);
            return;
        }
        let rect = ui.available_rect_before_wrap();
        let painter = ui.painter_at(rect);
        crate::figures::affordance::paint(ui.ctx(), &painter, rect, view);
        for (r, c, cell) in view.cells(rect) {
            let name = format!("{} / {}", view.rows[r].0, view.tasks[c]);
            let response = ui.interact(cell, ui.scope_id().with(("cell", r, c)), Sense::click());
            response.widget_info(|| WidgetInfo::labeled(egui::Role::Button, true, &name));
            if response
                .on_hover_text(format!("{name}: click to open in 3D"))
                .clicked()
            {
                self.orbiting = Some(Orbiting {
                    object: r,
                    task: c,
                    orbit: Orbit::default(),
                    image: None,
                });
            }
        }
    }

    fn orbit_ui(&mut self, ui: &mut Ui, t: &Trained) {
        let (Ok(view), Some(a)) = (&t.affordance, &t.evaluation.affordance) else {
            return;
        };
        let o = self.orbiting.as_mut().expect("orbiting");
        let mut back = false;
        ui.horizontal(|ui| {
            back = ui
                .button("Back to the grid")
                .on_hover_text("Back to the affordance grid")
                .clicked();
            ui.label(&view.rows[o.object].0);
            let before = o.task;
            egui::ComboBox::from_label("task")
                .selected_text(&view.tasks[o.task])
                .show_ui(ui, |ui| {
                    for (k, name) in view.tasks.iter().enumerate() {
                        ui.selectable_value(&mut o.task, k, name);
                    }
                })
                .response
                .on_hover_text("The task whose grasp likelihood colours the sphere");
            if o.task != before {
                o.image = None;
            }
            if ui
                .button("Reset camera")
                .on_hover_text("The figure's view")
                .clicked()
            {
                o.orbit = Orbit::default();
                o.image = None;
            }
            ui.label(format!(
                "p({} | object) = {:.3} · drag to rotate, scroll to zoom",
                view.tasks[o.task], view.rows[o.object].2[o.task]
            ));
        });
        if back {
            self.orbiting = None;
            return;
        }
        let rect = ui.available_rect_before_wrap();
        let response = ui.interact(rect, ui.scope_id().with("orbit"), Sense::drag());
        if response.dragged() {
            let d = response.drag_delta();
            o.orbit.rotate(d.x * 0.01, d.y * 0.01);
            o.image = None;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                o.orbit.zoom((-scroll / 300.0).exp());
                o.image = None;
            }
        }
        if o.image.is_none() {
            let device = self.device.get_or_insert_with(|| {
                Headless::new()
                    .map(|h| {
                        let r = Renderer3d::new(h.device());
                        (h, r)
                    })
                    .map_err(|e| e.to_string())
            });
            let (name, _, _, _) = &view.rows[o.object];
            let cell = match device {
                Ok((h, r)) => {
                    let object = a.objects.iter().find(|x| &x.object == name);
                    let mesh = t.meshes.iter().find(|(n, _)| n == name).map(|(_, m)| m);
                    match (object, mesh) {
                        (Some(object), Some(mesh)) => render_cell(
                            r,
                            h.device(),
                            h.queue(),
                            a,
                            object,
                            mesh,
                            o.task,
                            o.orbit,
                            ORBIT_SIZE,
                        )
                        .map_err(|e| e.to_string()),
                        _ => Err(format!("no mesh for {name}")),
                    }
                }
                Err(e) => Err(e.clone()),
            };
            match cell {
                Ok(image) => {
                    let pixels = ColorImage::from_rgba_unmultiplied(
                        [image.width() as usize, image.height() as usize],
                        image.as_raw(),
                    );
                    o.image = Some(
                        ui.ctx()
                            .load_texture("orbit", pixels, TextureOptions::LINEAR),
                    );
                }
                Err(e) => {
                    ui.colored_label(ui.visuals().error_fg_color, e);
                    return;
                }
            }
        }
        if let Some(tex) = &o.image {
            let side = rect.width().min(rect.height());
            let r = egui::Rect::from_center_size(rect.center(), egui::vec2(side, side));
            ui.painter_at(rect).image(
                tex.id(),
                r,
                egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                egui::Color32::WHITE,
            );
        }
    }
}
