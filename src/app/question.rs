//! The question panel: which discrete stream the run predicts (Table I's target) and from
//! which groups of streams. It starts as the data's own question (`streams.json`) and edits
//! the run configuration's `[evaluate]`; a retrain asks the new question (the numbers of
//! states of the evidence streams are chosen for it).

use crate::dataset::StreamKind;
use crate::pipeline::PipelineConfig;
use crate::pipeline::config::EvaluateOptions;

use super::job::Trained;

/// Draws the panel; returns whether the configured question differs from the one the trained
/// model answers (a retrain applies it).
pub fn ui(ui: &mut egui::Ui, config: &mut PipelineConfig, t: &Trained) -> bool {
    let asked: EvaluateOptions = config.evaluate.for_data(&t.data.manifest);
    let specs = &t.data.manifest.streams;
    let target = asked.target.clone();
    egui::ComboBox::from_label("target")
        .selected_text(target.clone().unwrap_or_else(|| "none".into()))
        .show_ui(ui, |ui| {
            // Data with a question of its own always ask one (unset falls back to it).
            if t.data.manifest.question.is_none()
                && ui.selectable_label(target.is_none(), "none").clicked()
            {
                config.evaluate.target = None;
                config.evaluate.evidence_groups = None;
            }
            for s in specs.iter().filter(|s| s.kind == StreamKind::Discrete) {
                let chosen = target.as_deref() == Some(s.name.as_str());
                if ui.selectable_label(chosen, &s.name).clicked() && !chosen {
                    config.evaluate.target = Some(s.name.clone());
                    // The new target's evidence: the data's groups for it, else every other.
                    config.evaluate.evidence_groups = None;
                }
            }
        })
        .response
        .on_hover_text("The discrete stream Table I predicts from the evidence groups");
    if let Some(name) = &target {
        let groups = t.data.manifest.other_groups(name);
        let mut evidence = asked.evidence_groups.clone().unwrap_or_default();
        ui.horizontal_wrapped(|ui| {
            ui.label("evidence:");
            for g in &groups {
                let mut on = evidence.contains(g);
                if ui.checkbox(&mut on, g).changed() {
                    if on {
                        evidence.push(g.clone());
                    } else {
                        evidence.retain(|x| x != g);
                    }
                    config.evaluate.target = Some(name.clone());
                    config.evaluate.evidence_groups = Some(evidence.clone());
                }
            }
        });
    }
    let answered = &t.model.config.evaluate;
    let pending = config.evaluate.for_data(&t.data.manifest);
    let differs =
        pending.target != answered.target || pending.evidence_groups != answered.evidence_groups;
    if differs {
        ui.label(egui::RichText::new("retrain to ask this question").weak());
    }
    differs
}
