//! The streams panel: the continuous streams to pick from, and the selected stream's GP-LVM
//! options — Q, M, the separation prior (on/off, β_U, θ_U), iterations — as overrides of the
//! run configuration, with the automatic-M suggestion and its curve beside the M slider.

use super::job::Trained;
use crate::figures::plot::{CROSS, INK};
use crate::pipeline::PipelineConfig;
use crate::pipeline::config::StreamOverrides;
use egui::{Sense, Stroke, Ui, vec2};

/// Largest M the slider offers.
pub const MAX_M: usize = 40;

/// What the panel asks of the explorer.
#[derive(Debug, PartialEq, Eq)]
pub enum Action {
    None,
    Select(String),
    Retrain(String),
}

/// The list of streams and the selected stream's options.
pub fn ui(
    ui: &mut Ui,
    config: &mut PipelineConfig,
    trained: Option<&Trained>,
    selected: Option<&str>,
    busy: bool,
) -> Action {
    let mut action = Action::None;
    let Some(t) = trained else {
        ui.label("The streams appear when the first training finishes.");
        return action;
    };
    let names = t.run().continuous_streams();
    for &n in &names {
        let s = t.model.stream(n).expect("a stream");
        let m = t.model.models[s].as_ref().expect("continuous");
        let text = format!(
            "{n}  ({}, M = {})",
            t.model.streams[s].group,
            m.gplvm.params.m()
        );
        if ui
            .selectable_label(selected == Some(n), text)
            .on_hover_text(&t.model.streams[s].description)
            .clicked()
        {
            action = Action::Select(n.to_string());
        }
    }
    let Some(name) = selected.filter(|n| names.contains(n)) else {
        return action;
    };
    ui.separator();
    let s = t.model.stream(name).expect("a stream");
    let m = t.model.models[s].as_ref().expect("continuous");
    ui.heading(format!("{name}: GP-LVM"));
    let mut opts = config.stream(name);
    let automatic = config.auto_m.enabled && !config.inducing_fixed(name);
    let trained_m = m.gplvm.params.m();
    if automatic {
        // The slider shows what the automatic choice took.
        opts.inducing = trained_m;
    }
    let before = (opts.clone(), automatic);
    let mut auto = automatic;
    ui.add(egui::Slider::new(&mut opts.latent, 1..=5).text("Q"))
        .on_hover_text("Latent dimensions of this stream's GP-LVM");
    ui.add_enabled_ui(!auto, |ui| {
        ui.add(egui::Slider::new(&mut opts.inducing, 2..=MAX_M).text("M"))
            .on_hover_text("Inducing points: the stream's number of states");
    });
    if config.auto_m.enabled {
        ui.checkbox(&mut auto, "choose M automatically").on_hover_text(
            "Fit each candidate M and take the largest whose inducing points are nearly all used",
        );
    }
    ui.checkbox(&mut opts.prior, "separation prior on U")
        .on_hover_text("p(U): pushes the inducing points apart so each becomes a cluster centre");
    ui.add_enabled_ui(opts.prior, |ui| {
        ui.add(
            egui::DragValue::new(&mut opts.prior_beta)
                .range(0.01..=1e4)
                .speed(0.1)
                .prefix("β_U "),
        )
        .on_hover_text("Precision of the separation prior: larger pushes harder");
        ui.add(
            egui::DragValue::new(&mut opts.prior_width)
                .range(0.01..=10.0)
                .speed(0.01)
                .prefix("θ_U "),
        )
        .on_hover_text("Width of the prior's RBF, in lengthscales: how far the push reaches");
    });
    ui.add(
        egui::DragValue::new(&mut opts.iters)
            .range(10..=20000)
            .speed(10)
            .prefix("iterations "),
    )
    .on_hover_text("Optimiser steps of the fit");
    if (opts.clone(), auto) != before {
        let o = config.stream_overrides_mut(name);
        *o = StreamOverrides {
            latent: Some(opts.latent),
            inducing: (!auto).then_some(opts.inducing),
            iters: Some(opts.iters),
            prior: Some(opts.prior),
            prior_beta: Some(opts.prior_beta),
            prior_width: Some(opts.prior_width),
            compare_without_prior: Some(opts.compare_without_prior),
        };
    }
    let pending = opts.latent != m.gplvm.params.q()
        || (!auto && opts.inducing != trained_m)
        || opts.prior != m.gplvm.options.prior.is_some();
    if pending {
        ui.colored_label(
            egui::Color32::from_rgb(200, 120, 0),
            "changed: retrain the stream to see it",
        );
    }
    if ui
        .add_enabled(!busy, egui::Button::new(format!("Retrain {name}")))
        .on_hover_text("Refit this stream's GP-LVM with these options, then the network")
        .clicked()
    {
        action = Action::Retrain(name.to_string());
    }
    if let Some(curve) = &m.auto_m {
        ui.separator();
        ui.label(format!(
            "automatic M: {} (states used against M)",
            curve.chosen
        ));
        curve_plot(ui, curve, trained_m);
        if !auto
            && ui
                .button(format!("use M = {}", curve.chosen))
                .on_hover_text("Set the slider to the suggestion")
                .clicked()
        {
            config.stream_overrides_mut(name).inducing = Some(curve.chosen);
        }
    }
    action
}

/// States used against M: the automatic choice's curve, the diagonal (every point used), the
/// chosen M and the trained M.
fn curve_plot(ui: &mut Ui, curve: &crate::pipeline::model::AutoMCurve, trained_m: usize) {
    let (rect, _) =
        ui.allocate_exact_size(vec2(ui.available_width().min(220.0), 120.0), Sense::hover());
    let p = ui.painter_at(rect);
    p.rect_filled(rect, 2.0, egui::Color32::WHITE);
    let max = curve
        .points
        .iter()
        .map(|q| q.m)
        .max()
        .unwrap_or(1)
        .max(trained_m) as f32;
    let inner = rect.shrink(10.0);
    let at = |m: f32, used: f32| {
        egui::pos2(
            inner.left() + m / max * inner.width(),
            inner.bottom() - used / max * inner.height(),
        )
    };
    p.line_segment(
        [at(0.0, 0.0), at(max, max)],
        Stroke::new(1.0, egui::Color32::LIGHT_GRAY),
    );
    let line: Vec<egui::Pos2> = curve
        .points
        .iter()
        .map(|q| at(q.m as f32, q.states_used as f32))
        .collect();
    p.add(egui::Shape::line(line.clone(), Stroke::new(1.5, INK)));
    for (q, s) in curve.points.iter().zip(&line) {
        let colour = if q.m == curve.chosen { CROSS } else { INK };
        p.circle_filled(*s, if q.m == curve.chosen { 4.0 } else { 2.5 }, colour);
    }
    let x = at(trained_m as f32, 0.0).x;
    p.line_segment(
        [egui::pos2(x, inner.top()), egui::pos2(x, inner.bottom())],
        Stroke::new(1.0, egui::Color32::from_rgb(31, 119, 180)),
    );
}
