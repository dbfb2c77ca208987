//! The streams panel: the continuous streams to pick from, and the selected stream's GP-LVM
//! options — Q, M, the separation prior (on/off, β_U, θ_U), iterations — and its number of
//! network states K, as overrides of the run configuration, with the criterion that chose K
//! (and the automatic-M suggestion, when on) drawn under the sliders.

use super::job::Trained;
use crate::figures::plot::{CROSS, INK};
use crate::pipeline::PipelineConfig;
use crate::pipeline::config::{Latent, MCriterion, StreamOverrides};
use egui::{Sense, Stroke, Ui, vec2};

/// Largest M the slider offers.
pub const MAX_M: usize = 40;

/// What the panel asks of the explorer.
#[derive(Debug, PartialEq, Eq)]
pub enum Action {
    None,
    Select(String),
    Retrain(String),
    /// Fit the stream at each M of the sweep, side by side ([`super::sweep`]).
    Sweep(String),
}

/// A stream the running job is fitting or has fitted: its M and how many of its inducing
/// points own a row's ψ1 state at the latest step (the most states K can be).
#[derive(Clone, Debug)]
pub struct Fitting {
    pub name: String,
    pub done: bool,
    pub m: usize,
    pub in_use: usize,
}

impl Fitting {
    /// What the streams list says of the fit.
    fn label(&self) -> String {
        let how = if self.done { "fitted" } else { "fitting…" };
        format!("M = {}, K ≤ {}, {how}", self.m, self.in_use)
    }
}

/// Streams listed before the list scrolls and offers a filter.
const LISTED: usize = 12;

/// The list of streams (filtered by `filter`: a part of the name or the group) and the
/// selected stream's options.
///
/// Before the first run is ready, the streams fitted so far (`so_far`: name, whether its fit
/// is done) are listed to pick whose latent space to watch; while a stream is retrained its
/// line shows its fit's M and the inducing points in use instead of the last run's M and K.
pub fn ui(
    ui: &mut Ui,
    config: &mut PipelineConfig,
    trained: Option<&Trained>,
    selected: Option<&str>,
    filter: &mut String,
    busy: bool,
    so_far: &[Fitting],
) -> Action {
    let mut action = Action::None;
    let Some(t) = trained else {
        if so_far.is_empty() {
            ui.label("The streams appear as they are fitted.");
        }
        for f in so_far {
            let n = &f.name;
            let text = format!("{n}  ({})", f.label());
            if ui
                .selectable_label(selected == Some(n.as_str()), text)
                .on_hover_text(
                    "Show its latent space as it is fitted; its options follow with the run",
                )
                .clicked()
            {
                action = Action::Select(n.clone());
            }
        }
        return action;
    };
    let names = t.run().continuous_streams();
    let many = names.len() > LISTED;
    if many {
        ui.add(
            egui::TextEdit::singleline(filter)
                .hint_text("filter: name or group")
                .desired_width(f32::INFINITY),
        )
        .on_hover_text("Show the streams whose name or group contains this text");
    }
    let wanted = filter.trim().to_lowercase();
    let mut list = |ui: &mut Ui| {
        for &n in &names {
            let s = t.model.stream(n).expect("a stream");
            let group = &t.model.streams[s].group;
            if many
                && !wanted.is_empty()
                && !n.to_lowercase().contains(&wanted)
                && !group.to_lowercase().contains(&wanted)
            {
                continue;
            }
            let m = t.model.models[s].as_ref().expect("continuous");
            let text = match so_far.iter().find(|f| f.name == n && busy) {
                Some(f) => format!("{n}  ({group}, {})", f.label()),
                None => format!("{n}  ({group}, M = {}, K = {})", m.gplvm.params.m(), m.k()),
            };
            if ui
                .selectable_label(selected == Some(n), text)
                .on_hover_text(&t.model.streams[s].description)
                .clicked()
            {
                action = Action::Select(n.to_string());
            }
        }
    };
    if many {
        // The list scrolls on its own, so the selected stream's options stay in view.
        egui::ScrollArea::vertical()
            .id_salt("streams list")
            .max_height(LISTED as f32 * 23.0)
            .show(ui, list);
    } else {
        list(ui);
    }
    let Some(name) = selected.filter(|n| names.contains(n)) else {
        return action;
    };
    ui.separator();
    let s = t.model.stream(name).expect("a stream");
    let m = t.model.models[s].as_ref().expect("continuous");
    ui.heading(format!("{name}: GP-LVM"));
    let columns = t.model.streams[s].columns.len();
    let mut opts = config.stream(name, columns);
    // Training caps Q at the stream's columns (Q ≤ D); the slider shows what it fits, or
    // what ARD chose.
    let trained_q = m.gplvm.params.q();
    let mut q = opts.latent.fixed(columns).unwrap_or(trained_q);
    let mut q_auto = opts.latent == Latent::Auto;
    let automatic = config.auto_m.enabled && !config.inducing_fixed(name);
    let trained_m = m.gplvm.params.m();
    if automatic {
        // The slider shows what the automatic choice took.
        opts.inducing = trained_m;
    }
    let fixed_k = config.k_fixed(name, columns, m.gplvm.params.m());
    // A one-column stream under `states.one_column = "components"` has K = M: K follows the M
    // slider, and only the configuration (`one_column = "chosen"`, or its `states`) changes that.
    let follows_m = fixed_k.is_some() && config.states_fixed(name).is_none();
    let states_auto = config.states.automatic && fixed_k.is_none();
    let mut k = fixed_k.unwrap_or(m.k());
    let before = (opts.clone(), automatic, k, states_auto, q, q_auto);
    let mut auto = automatic;
    let mut k_auto = states_auto;
    ui.horizontal(|ui| {
        ui.add_enabled_ui(!q_auto, |ui| {
            ui.add(egui::Slider::new(&mut q, 1..=columns.clamp(1, 5)).text("Q"))
                .on_hover_text("Latent dimensions of this stream's GP-LVM (at most its columns)");
        });
        ui.checkbox(&mut q_auto, "by ARD").on_hover_text(
            "Choose Q: fit more dimensions on a sample of rows, keep those the lengthscales use",
        );
    });
    if let Some(c) = &m.latent_choice {
        let r: Vec<String> = c.relevance.iter().map(|r| format!("{r:.2}")).collect();
        ui.label(format!(
            "ARD of a {}-D fit on {} rows kept {}: relevance {}",
            c.explored,
            c.rows,
            c.chosen,
            r.join(", ")
        ));
    }
    ui.add_enabled_ui(!auto, |ui| {
        ui.add(egui::Slider::new(&mut opts.inducing, 2..=MAX_M).text("M"))
            .on_hover_text(
                "Inducing points: the GP's resolution and the latent mixture's components",
            );
    });
    // The paper's rule has one state per inducing point; every other rule has a K.
    let merged = !m.paper_states();
    if follows_m {
        k = opts.inducing;
    }
    ui.add_enabled_ui(merged && !k_auto && !follows_m, |ui| {
        ui.add(egui::Slider::new(&mut k, 1..=opts.inducing.max(1)).text("K"))
            .on_hover_text(if follows_m {
                "One column: every mixture component is a state, K = M (states.one_column)"
            } else {
                "The stream's states in the network"
            });
    });
    if let Some(naive) = &m.naive {
        ui.label(format!(
            "states: {} of the columns (states.rule)",
            naive.bins.rule().name()
        ));
    }
    if merged && config.states.automatic && !follows_m {
        ui.checkbox(&mut k_auto, "choose K with the network")
            .on_hover_text(
                "Take the K of largest joint criterion: network score plus the states' emission",
            );
    }
    if config.auto_m.enabled {
        ui.checkbox(&mut auto, "choose M automatically")
            .on_hover_text(match config.auto_m.criterion {
                MCriterion::Used => {
                    "Fit each candidate M and take the largest whose inducing points are nearly all used"
                }
                MCriterion::HeldOut => {
                    "Fit each candidate M on most rows and take the smallest whose bound on the others is within an error of the best"
                }
            });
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
    if (opts.clone(), auto, k, k_auto, q, q_auto) != before {
        let o = config.stream_overrides_mut(name);
        // (not edited here: kept as the configuration set it)
        let (fit_rows, latent_max) = (o.fit_rows, o.latent_max);
        *o = StreamOverrides {
            latent: Some(if q_auto {
                Latent::Auto
            } else {
                Latent::Fixed(q)
            }),
            latent_max,
            inducing: (!auto).then_some(opts.inducing),
            iters: Some(opts.iters),
            prior: Some(opts.prior),
            prior_beta: Some(opts.prior_beta),
            prior_width: Some(opts.prior_width),
            compare_without_prior: Some(opts.compare_without_prior),
            fit_rows,
            states: (merged && !k_auto && !follows_m).then_some(k),
        };
    }
    let pending = (!q_auto && q != trained_q)
        || (!auto && opts.inducing != trained_m)
        || opts.prior != m.gplvm.options.prior.is_some()
        || (merged && !k_auto && k != m.k());
    if pending {
        ui.colored_label(
            egui::Color32::from_rgb(200, 120, 0),
            "changed: retrain the stream to see it",
        );
    }
    ui.horizontal(|ui| {
        if ui
            .add_enabled(!busy, egui::Button::new(format!("Retrain {name}")))
            .on_hover_text("Refit this stream's GP-LVM with these options, then the network")
            .clicked()
        {
            action = Action::Retrain(name.to_string());
        }
        let ms = crate::pipeline::sweep::DEFAULT_MS
            .map(|m| m.to_string())
            .join(", ");
        if ui
            .add_enabled(!busy, egui::Button::new("Sweep M"))
            .on_hover_text(format!(
                "Retrain this stream at M = {ms} (each warm from its current fit) and show \
                 them side by side with their numbers; click one to take it"
            ))
            .clicked()
        {
            action = Action::Sweep(name.to_string());
        }
    });
    if let Some(curve) = m.curves().0.filter(|c| c.points.len() > 1) {
        let points = curve.points.iter().map(|p| (p.k, p.criterion));
        curve_plot(
            ui,
            &format!("K by J: {} (criterion J against K)", curve.chosen),
            points,
            (curve.chosen, m.k()),
            false,
        );
    }
    if let Some(curve) = m.curves().1 {
        let points = curve.points.iter().map(|p| (p.k, p.log_likelihood));
        curve_plot(
            ui,
            &format!(
                "K for {}: {} (held-out ln p({0} | evidence) against K)",
                curve.target, curve.chosen
            ),
            points,
            (curve.chosen, m.k()),
            false,
        );
    }
    if let Some(curve) = &m.auto_m {
        let read = if curve.held_out() {
            "held-out bound per row less the best's, against M"
        } else {
            "states used against M"
        };
        curve_plot(
            ui,
            &format!("automatic M: {} ({read})", curve.chosen),
            curve.read().into_iter(),
            (curve.chosen, trained_m),
            !curve.held_out(),
        );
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

/// A choice's curve under its title (x: the candidate, y: its value), the chosen x in red and
/// the trained x as a blue line; with `diagonal`, the line y = x (states used: every point
/// used).
fn curve_plot(
    ui: &mut Ui,
    title: &str,
    points: impl Iterator<Item = (usize, f64)>,
    (chosen, trained): (usize, usize),
    diagonal: bool,
) {
    ui.separator();
    ui.label(title);
    let points: Vec<(f32, f32)> = points.map(|(x, y)| (x as f32, y as f32)).collect();
    let (chosen, trained) = (chosen as f32, trained as f32);
    let (rect, _) =
        ui.allocate_exact_size(vec2(ui.available_width().min(220.0), 120.0), Sense::hover());
    let p = ui.painter_at(rect);
    p.rect_filled(rect, 2.0, egui::Color32::WHITE);
    let x_max = points.iter().map(|q| q.0).fold(trained, f32::max).max(1.0);
    let (mut y_lo, mut y_hi) = points
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), q| {
            (a.min(q.1), b.max(q.1))
        });
    if diagonal {
        (y_lo, y_hi) = (0.0, y_hi.max(x_max));
    }
    if !(y_hi.is_finite() && y_lo.is_finite()) || y_hi <= y_lo {
        (y_lo, y_hi) = (y_lo - 1.0, y_lo + 1.0);
    }
    let x_lo = if diagonal {
        0.0
    } else {
        points.iter().map(|q| q.0).fold(trained, f32::min)
    };
    let x_span = (x_max - x_lo).max(1.0);
    let inner = rect.shrink(10.0);
    let at = |x: f32, y: f32| {
        egui::pos2(
            inner.left() + (x - x_lo) / x_span * inner.width(),
            inner.bottom() - (y - y_lo) / (y_hi - y_lo) * inner.height(),
        )
    };
    if diagonal {
        p.line_segment(
            [at(0.0, 0.0), at(x_max, x_max)],
            Stroke::new(1.0, egui::Color32::LIGHT_GRAY),
        );
    }
    let line: Vec<egui::Pos2> = points.iter().map(|q| at(q.0, q.1)).collect();
    p.add(egui::Shape::line(line.clone(), Stroke::new(1.5, INK)));
    for (q, s) in points.iter().zip(&line) {
        let mine = q.0 == chosen;
        p.circle_filled(
            *s,
            if mine { 4.0 } else { 2.5 },
            if mine { CROSS } else { INK },
        );
    }
    let x = at(trained, y_lo).x;
    p.line_segment(
        [egui::pos2(x, inner.top()), egui::pos2(x, inner.bottom())],
        Stroke::new(1.0, egui::Color32::from_rgb(31, 119, 180)),
    );
}
