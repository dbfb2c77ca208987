//! The run's report: `report.json` (the numbers, machine-readable) and `report.md` (the same,
//! for a reader), from an [`Evaluation`].

use super::evaluate::{Confusion, Evaluation};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// The summary written to `report.json`; `seconds` are the stages' wall times.
pub fn report_json(e: &Evaluation, seconds: &[(String, f64)]) -> Value {
    let c = e.classification.as_ref();
    let stats = |s: &super::model::SeparationStats| {
        json!({
            "m": s.m, "q": s.q, "elbo": s.elbo, "states_used": s.states_used,
            "min_separation": s.min_separation, "mean_separation": s.mean_separation,
            "mean_max_responsibility": s.mean_max_responsibility,
        })
    };
    json!({
        "tasks": c.map(|c| c.classes.clone()),
        "confusion": c.map(|c| c.network.counts.clone()),
        "accuracy_per_task": c.map(|c| c.network.accuracy_per_class.clone()),
        "accuracy": c.map(|c| c.network.accuracy),
        "baseline_confusion": c.map(|c| c.baseline.counts.clone()),
        "baseline_accuracy_per_task": c.map(|c| c.baseline.accuracy_per_class.clone()),
        "baseline_accuracy": c.map(|c| c.baseline.accuracy),
        "baseline": c.map(|c| c.baseline_name.clone()),
        "evidence": c.map(|c| c.evidence.clone()),
        "test_rows": c.map(|c| c.test_rows),
        "affordance": e.affordance.as_ref().map(|a| json!(a.by_class)),
        "streams": e.streams.iter().map(|s| (s.name.clone(), json!({
            "group": s.group,
            "with_prior": stats(&s.with_prior),
            "without_prior": s.without_prior.as_ref().map(stats),
            "auto_m": s.auto_m,
        }))).collect::<serde_json::Map<_, _>>(),
        "edges": e.structure.edges,
        "true_edges": e.structure.true_edges,
        "shd": e.structure.shd,
        "search": e.structure.search,
        "seconds": seconds.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
    })
}

fn confusion_table(out: &mut String, classes: &[String], c: &Confusion) {
    let _ = writeln!(
        out,
        "| true \\ predicted | {} | accuracy |",
        classes.join(" | ")
    );
    let _ = writeln!(out, "|---|{}---|", "---|".repeat(classes.len()));
    for (i, row) in c.counts.iter().enumerate() {
        let n = row.iter().sum::<usize>().max(1) as f64;
        let cells: Vec<String> = row
            .iter()
            .map(|&k| format!("{k} ({:.0} %)", 100.0 * k as f64 / n))
            .collect();
        let _ = writeln!(
            out,
            "| {} | {} | {:.1} % |",
            classes[i],
            cells.join(" | "),
            100.0 * c.accuracy_per_class[i]
        );
    }
    let _ = writeln!(out, "\nOverall accuracy {:.1} %.\n", 100.0 * c.accuracy);
}

/// `report.md`.
pub fn report_markdown(e: &Evaluation, seconds: &[(String, f64)]) -> String {
    let mut out = String::from("# latentbn run report\n\n");
    if let Some(c) = &e.classification {
        let _ = writeln!(
            out,
            "## Table I: {} from {} ({} held-out rows)\n\nThe network: argmax p({} | evidence).\n",
            c.target,
            c.evidence.join(", "),
            c.test_rows,
            c.target
        );
        confusion_table(&mut out, &c.classes, &c.network);
        let _ = writeln!(out, "Baseline: {}.\n", c.baseline_name);
        confusion_table(&mut out, &c.classes, &c.baseline);
    }
    if let Some(a) = &e.affordance {
        let _ = writeln!(out, "## Fig. 2: p(task | object streams), mean per class\n");
        let _ = writeln!(
            out,
            "| class | {} |\n|---|{}",
            a.tasks.join(" | "),
            "---|".repeat(a.tasks.len())
        );
        for (class, m) in &a.by_class {
            let cells: Vec<String> = a.tasks.iter().map(|t| format!("{:.3}", m[t])).collect();
            let _ = writeln!(out, "| {class} | {} |", cells.join(" | "));
        }
        out.push('\n');
    }
    let _ = writeln!(
        out,
        "## Fig. 1: inducing points with and without the separation prior\n\n| stream | M | Q | states used | min sep. | mean sep. | mean max resp. | without prior: states used | min sep. | mean sep. | mean max resp. | automatic M (M: states used) |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for s in &e.streams {
        let w = &s.with_prior;
        let wo = s
            .without_prior
            .as_ref()
            .map_or("| – | – | – | –".to_string(), |o| {
                format!(
                    "| {} | {:.3} | {:.3} | {:.3}",
                    o.states_used, o.min_separation, o.mean_separation, o.mean_max_responsibility
                )
            });
        let auto = s.auto_m.as_ref().map_or("–".to_string(), |a| {
            let pts: Vec<String> = a
                .points
                .iter()
                .map(|p| format!("{}: {}", p.m, p.states_used))
                .collect();
            format!("**{}** ({})", a.chosen, pts.join(", "))
        });
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.3} {wo} | {auto} |",
            s.name,
            w.m,
            w.q,
            w.states_used,
            w.min_separation,
            w.mean_separation,
            w.mean_max_responsibility
        );
    }
    let st = &e.structure;
    let edges: Vec<String> = st.edges.iter().map(|(p, c)| format!("{p} → {c}")).collect();
    let _ = writeln!(
        out,
        "\nSeparations in lengthscale units.\n\n## Structure\n\n{}.\n\nLearned edges ({}): {}.\n",
        st.search,
        edges.len(),
        edges.join(", ")
    );
    if let Some(shd) = st.shd {
        let _ = writeln!(
            out,
            "SHD between the CPDAGs of the learned and the generator's true structure ({} edges): {shd}.\n",
            st.true_edges.len()
        );
    }
    let times: Vec<String> = seconds
        .iter()
        .map(|(k, v)| format!("{k} {v:.1} s"))
        .collect();
    let _ = writeln!(out, "## Time\n\n{}.", times.join(", "));
    out
}
