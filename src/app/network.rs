//! The network view: the learned graph with every node's posterior as bars; clicking a node
//! selects it, and the evidence panel sets a state, a soft (likelihood) distribution or
//! nothing. The posteriors come from one junction-tree propagation per change of evidence.

use super::job::Trained;
use crate::bn::evidence::Evidence;
use crate::figures::graph::{self, GraphView};
use egui::{Sense, Ui, WidgetInfo};
use std::collections::BTreeMap;

/// Every stream's posterior, or why the evidence has none.
pub type Marginals = Result<Vec<Vec<f64>>, String>;

/// The panel's state.
#[derive(Default)]
pub struct NetworkPanel {
    /// Evidence by stream.
    pub evidence: BTreeMap<usize, Evidence>,
    /// The node whose evidence the side panel edits.
    pub selected: Option<usize>,
    view: Option<(u64, GraphView)>,
    /// Posteriors (or why there are none) for the run generation and the evidence they
    /// were computed with: any change of either recomputes them.
    posteriors: Option<(u64, BTreeMap<usize, Evidence>, Marginals)>,
}

impl NetworkPanel {
    /// Forgets evidence and caches (a new run).
    pub fn reset(&mut self) {
        *self = NetworkPanel::default();
    }

    /// The posterior of every stream given the evidence.
    pub fn posteriors(&mut self, t: &Trained, generation: u64) -> &Marginals {
        if self
            .posteriors
            .as_ref()
            .is_none_or(|(g, e, _)| *g != generation || *e != self.evidence)
        {
            let ev: Vec<(usize, Evidence)> =
                self.evidence.iter().map(|(&v, e)| (v, e.clone())).collect();
            let p = t.model.marginals(&ev).map_err(|e| e.to_string());
            self.posteriors = Some((generation, self.evidence.clone(), p));
        }
        &self.posteriors.as_ref().expect("just set").2
    }

    /// The graph with posterior bars; nodes are buttons (named after their stream).
    pub fn ui(&mut self, ui: &mut Ui, t: &Trained, generation: u64) {
        if self.view.as_ref().is_none_or(|(g, _)| *g != generation) {
            let groups: Vec<String> = t.model.streams.iter().map(|s| s.group.clone()).collect();
            let v = GraphView::with_node(
                &t.model.network,
                &groups,
                "learned network: click a node to set evidence",
                (120.0, 76.0),
            );
            self.view = Some((generation, v));
        }
        let posteriors = self.posteriors(t, generation).as_ref().ok().cloned();
        let (_, view) = self.view.as_mut().expect("just set");
        view.posteriors = posteriors;
        // The graph at the panel's size, or larger (scrolled) where many streams would shrink
        // the nodes to less than four fifths of the legible size.
        let avail = ui.available_size();
        let need = view.figure_size((avail.x as u32, avail.y as u32));
        let fits = need.0 as f32 <= 1.25 * avail.x && need.1 as f32 <= 1.25 * avail.y;
        let (w, h) = if fits {
            (avail.x as u32, avail.y as u32)
        } else {
            need
        };
        let view = &*view;
        let (selected, evidence) = (self.selected, &self.evidence);
        let clicked = egui::ScrollArea::both()
            .auto_shrink(false)
            .show(ui, |ui| {
                let (rect, _) =
                    ui.allocate_exact_size(egui::vec2(w as f32, h as f32), Sense::hover());
                nodes(ui, rect, view, selected, evidence)
            })
            .inner;
        if let Some(v) = clicked {
            self.selected = Some(v);
        }
    }

    /// The evidence editor of the selected node, and the posterior of each stream in numbers.
    pub fn side(&mut self, ui: &mut Ui, t: &Trained, generation: u64) {
        ui.heading("Evidence");
        if self.evidence.is_empty() {
            ui.label("none: the bars are the prior marginals");
        }
        let mut clear = None;
        for (&v, e) in &self.evidence {
            ui.horizontal(|ui| {
                let name = &t.model.streams[v].name;
                let states = &t.model.network.vars[v].states;
                let text = match e {
                    Evidence::Hard(k) => format!("{name} = {}", states[*k]),
                    _ => format!("{name}: soft"),
                };
                ui.label(text);
                if ui
                    .small_button("×")
                    .on_hover_text(format!("Clear the evidence on {name}"))
                    .clicked()
                {
                    clear = Some(v);
                }
            });
        }
        if let Some(v) = clear {
            self.evidence.remove(&v);
        }
        if !self.evidence.is_empty()
            && ui
                .button("Clear all")
                .on_hover_text("Remove every piece of evidence")
                .clicked()
        {
            self.evidence.clear();
        }
        if let Err(e) = self.posteriors(t, generation) {
            ui.colored_label(ui.visuals().error_fg_color, e.clone());
        }
        ui.separator();
        let Some(v) = self.selected else {
            ui.label("Click a node to set its evidence.");
            return;
        };
        let name = t.model.streams[v].name.clone();
        let states = t.model.network.vars[v].states.clone();
        ui.strong(&name);
        if ui
            .selectable_label(
                !self.evidence.contains_key(&v),
                format!("no evidence on {name}"),
            )
            .on_hover_text("Leave this stream unobserved")
            .clicked()
        {
            self.evidence.remove(&v);
        }
        egui::ScrollArea::vertical()
            .max_height(260.0)
            .show(ui, |ui| {
                for (k, s) in states.iter().enumerate() {
                    let on = matches!(self.evidence.get(&v), Some(Evidence::Hard(h)) if *h == k);
                    if ui
                        .selectable_label(on, format!("{name} = {s}"))
                        .on_hover_text("Observe this state (hard evidence)")
                        .clicked()
                    {
                        self.evidence.insert(v, Evidence::Hard(k));
                    }
                }
            });
        let soft = matches!(self.evidence.get(&v), Some(Evidence::Virtual(_)));
        if ui
            .selectable_label(soft, format!("{name}: soft evidence"))
            .on_hover_text(
                "A likelihood over the states (virtual evidence), e.g. a GP-LVM's soft assignment",
            )
            .clicked()
            && !soft
        {
            self.evidence
                .insert(v, Evidence::Virtual(vec![1.0; states.len()]));
        }
        if let Some(Evidence::Virtual(w)) = self.evidence.get_mut(&v) {
            for (k, s) in states.iter().enumerate() {
                ui.add(egui::Slider::new(&mut w[k], 0.0..=1.0).text(format!("λ({s})")))
                    .on_hover_text("Relative likelihood of this state");
            }
        }
        ui.separator();
        if let Ok(p) = self.posteriors(t, generation) {
            ui.label(format!("p({name} | evidence)"));
            for (s, q) in states.iter().zip(&p[v]) {
                ui.horizontal(|ui| {
                    ui.add(
                        egui::ProgressBar::new(*q as f32)
                            .desired_width(120.0)
                            .text(format!("{q:.3}")),
                    );
                    ui.label(s);
                });
            }
        }
    }
}

/// Paints the graph into `rect` and makes its nodes buttons; returns the node clicked.
fn nodes(
    ui: &mut Ui,
    rect: egui::Rect,
    view: &GraphView,
    selected: Option<usize>,
    evidence: &BTreeMap<usize, Evidence>,
) -> Option<usize> {
    let painter = ui.painter_at(rect);
    graph::paint(&painter, rect, view);
    let mut clicked = None;
    for (v, r) in view.node_rects(rect).into_iter().enumerate() {
        let name = view.names[v].clone();
        let response = ui.interact(r, ui.scope_id().with(("node", v)), Sense::click());
        response.widget_info(|| WidgetInfo::labeled(egui::Role::Button, true, &name));
        if selected == Some(v) || evidence.contains_key(&v) {
            let colour = if evidence.contains_key(&v) {
                egui::Color32::from_rgb(200, 30, 30)
            } else {
                ui.visuals().selection.stroke.color
            };
            painter.rect_stroke(
                r.expand(3.0),
                8.0,
                egui::Stroke::new(2.5, colour),
                egui::StrokeKind::Outside,
            );
        }
        if response.clicked() {
            clicked = Some(v);
        }
        response.on_hover_text(format!("{name}: click to set evidence"));
    }
    clicked
}
