//! The run's report: `report.json` (the numbers, machine-readable) and `report.md` (the same,
//! for a reader), from an [`Evaluation`].

use super::discretisers::DiscretiserResult;
use super::evaluate::{Confusion, Evaluation};
use super::recovery::Recovery;
use serde_json::{Value, json};
use std::fmt::Write as _;

/// The summary written to `report.json`; `seconds` are the stages' wall times (`train_*`:
/// the parts of `train`).
pub fn report_json(e: &Evaluation, seconds: &[(String, f64)]) -> Value {
    let c = e.classification.as_ref();
    let stats = |s: &super::model::SeparationStats| {
        json!({
            "m": s.m, "q": s.q, "elbo": s.elbo, "states_used": s.states_used,
            "min_separation": s.min_separation, "mean_separation": s.mean_separation,
            "mean_max_responsibility": s.mean_max_responsibility,
            "away_from_rows": s.away_from_rows,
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
        "mean_log_likelihood": c.and_then(|c| c.network.mean_log_likelihood),
        "soft_evidence": c.and_then(|c| c.network_soft.as_ref()).map(confusion_json),
        "hard_evidence": c.map(|c| confusion_json(c.hard())),
        "question_evidence": c.map(|c| if c.soft_headline() { "soft" } else { "hard" }),
        "question_check": e.question_check.as_ref().map(|q| json!({
            "rows": q.rows, "hard": q.hard, "soft": q.soft, "favoured": q.favoured(),
        })),
        "true_structure": c.and_then(|c| c.true_structure.as_ref()).map(confusion_json),
        "training_rows": c.and_then(|c| c.training_rows.as_ref()).map(confusion_json),
        "ceiling_accuracy_per_task": c.and_then(|c| c.ceiling.clone()),
        "variants": c.map(|c| c.variants.iter().map(|v| json!({
            "name": v.name, "score": v.score, "target_neighbours": v.target_neighbours,
            "edges": v.edges, "shd": v.shd,
            "accuracy_per_task": v.confusion.accuracy_per_class,
            "accuracy": v.confusion.accuracy,
            "mean_log_likelihood": v.confusion.mean_log_likelihood,
            "test_log_likelihood": v.test_log_likelihood,
        })).collect::<Vec<_>>()),
        "affordance": e.affordance.as_ref().map(|a| json!(a.by_class)),
        "affordance_shape_tv": e.affordance.as_ref().map(|a| a.objects.iter().map(|o| {
            let mut pairs = serde_json::Map::new();
            for i in 0..a.tasks.len() {
                for j in (i + 1)..a.tasks.len() {
                    pairs.insert(format!("{}|{}", a.tasks[i], a.tasks[j]), json!(o.shape_tv[i][j]));
                }
            }
            (o.object.clone(), Value::Object(pairs))
        }).collect::<serde_json::Map<_, _>>()),
        "affordance_mean_direction_z": e.affordance.as_ref().map(|a| a.objects.iter().map(|o| {
            (o.object.clone(), json!(a.tasks.iter().cloned().zip(o.mean_direction_z.iter().map(|z| json!(z))).collect::<serde_json::Map<_, _>>()))
        }).collect::<serde_json::Map<_, _>>()),
        "streams": e.streams.iter().map(|s| (s.name.clone(), json!({
            "group": s.group,
            "with_prior": stats(&s.with_prior),
            "without_prior": s.without_prior.as_ref().map(stats),
            "auto_m": s.auto_m,
            "latent_choice": s.latent_choice,
            "states": s.states,
            "state_rule": s.state_rule,
            "states_mean_max_weight": s.states_mean_max_weight,
            "states_curve": s.states_curve,
            "target_curve": s.target_curve,
            "target_information": s.target_information,
            "target_edge_cost": s.target_edge_cost,
            "set_aside": s.set_aside,
        }))).collect::<serde_json::Map<_, _>>(),
        "edges": e.structure.edges,
        "true_edges": e.structure.true_edges,
        "shd": e.structure.shd,
        "structure_test_log_likelihood": e.structure.test_log_likelihood,
        "search": e.structure.search,
        "recovery": e.recovery,
        "discretisers": e.discretisers,
        "missing": e.missing,
        "seconds": seconds.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
    })
}

/// A curve as `K: value` pairs, the chosen K in bold, values to `decimals` places.
fn curve_cell(
    points: impl Iterator<Item = (usize, f64)>,
    chosen: usize,
    decimals: usize,
) -> String {
    points
        .map(|(k, v)| {
            if k == chosen {
                format!("**{k}: {v:.decimals$}**")
            } else {
                format!("{k}: {v:.decimals$}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Recovery of a known world: the structure's numbers, the queries, then the states per stream.
fn recovery_section(out: &mut String, r: &Recovery) {
    let _ = writeln!(
        out,
        "## Recovery of the true world

SHD {}; skeleton precision {:.2}, recall {:.2}. \
         Mean KL of {} random queries' answers from the true network's: {:.4} nats \
         (answers ignoring the evidence: {:.4}){}.\n\n| stream | ARI | states (true) | states (chosen) |\n|---|---|---|---|",
        r.shd,
        r.skeleton_precision,
        r.skeleton_recall,
        r.queries,
        r.query_kl,
        r.query_kl_baseline,
        match r.queries_too_large {
            0 => String::new(),
            k => format!("; {k} more were too large for exact inference"),
        }
    );
    for (name, s) in &r.streams {
        let _ = writeln!(
            out,
            "| {name} | {:.3} | {} | {} |",
            s.ari, s.states_true, s.states_chosen
        );
    }
    out.push('\n');
}

/// The discretisers side by side: what each one's states give the same search.
fn discretisers_section(out: &mut String, rows: &[DiscretiserResult]) {
    let _ = writeln!(
        out,
        "## Discretisers under the same search\n\nEach continuous stream cut by each rule (K chosen as the model's), the network learned with the model's score over those states; test rows. Density: mean ln p_net(states) + Σ ln N(y | state) with per-state diagonal Gaussians over the standardised columns, the same for every rule. McNemar p: the exact test of the rule's test-row classifications against the model's — below 0.05, the two accuracies differ by more than this test set allows.\n\n| {} |\n|{}",
        DiscretiserResult::COLUMNS
            .join(" | ")
            .replace("(target | evidence)", "(target \\| evidence)"),
        "---|".repeat(DiscretiserResult::COLUMNS.len())
    );
    for r in rows {
        let _ = writeln!(out, "| {} |", r.cells(true).join(" | "));
    }
    out.push('\n');
}

fn confusion_json(c: &Confusion) -> Value {
    json!({
        "confusion": c.counts,
        "accuracy_per_task": c.accuracy_per_class,
        "accuracy": c.accuracy,
        "mean_log_likelihood": c.mean_log_likelihood,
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

/// Table I side by side with what bounds it, and the networks other scores learn.
fn where_lost(out: &mut String, c: &super::evaluate::Classification) {
    let pct = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.0} %", 100.0 * v));
    let col = |c: Option<&Confusion>, i: Option<usize>| {
        pct(c.map(|c| i.map_or(c.accuracy, |i| c.accuracy_per_class[i])))
    };
    let _ = writeln!(
        out,
        "### Where the information goes\n\nnetwork, training rows: the same network on the rows it was learned from (their hard states).\n\n| {} | network, hard evidence | network, soft evidence | network, training rows | true structure, same states | 5-NN | ceiling |\n|---|---|---|---|---|---|---|",
        c.target
    );
    for (i, name) in c.classes.iter().enumerate() {
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} | {} | {} |",
            col(Some(c.hard()), Some(i)),
            col(c.network_soft.as_ref(), Some(i)),
            col(c.training_rows.as_ref(), Some(i)),
            col(c.true_structure.as_ref(), Some(i)),
            col(Some(&c.baseline), Some(i)),
            pct(c.ceiling.as_ref().map(|v| v[i])),
        );
    }
    let ll = |c: Option<&Confusion>| {
        c.and_then(|c| c.mean_log_likelihood)
            .map_or("–".to_string(), |v| format!("{v:.3}"))
    };
    let _ = writeln!(
        out,
        "| overall | {} | {} | {} | {} | {} | |\n| mean ln p(true {}) | {} | {} | {} | {} | | |\n",
        col(Some(c.hard()), None),
        col(c.network_soft.as_ref(), None),
        col(c.training_rows.as_ref(), None),
        col(c.true_structure.as_ref(), None),
        col(Some(&c.baseline), None),
        c.target,
        ll(Some(c.hard())),
        ll(c.network_soft.as_ref()),
        ll(c.training_rows.as_ref()),
        ll(c.true_structure.as_ref()),
    );
    if c.variants.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "### Networks over the same states by other scores\n\nmean ln p(row): the test rows with every stream at its hard state.\n\n| rule | score | neighbours of {} | edges | SHD | accuracy | mean ln p(true {}) | mean ln p(row) |\n|---|---|---|---|---|---|---|---|",
        c.target, c.target
    );
    for v in &c.variants {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {:.1} % | {:.3} | {} |",
            v.name,
            v.score,
            v.target_neighbours.join(", "),
            v.edges,
            v.shd.map_or("–".to_string(), |d| d.to_string()),
            100.0 * v.confusion.accuracy,
            v.confusion.mean_log_likelihood.unwrap_or(f64::NAN),
            v.test_log_likelihood
                .map_or("–".to_string(), |l| format!("{l:.3}"))
        );
    }
    out.push('\n');
}

/// `report.md`.
pub fn report_markdown(e: &Evaluation, seconds: &[(String, f64)]) -> String {
    let mut out = String::from("# latentbn run report\n\n");
    if let Some(c) = &e.classification {
        let _ = writeln!(
            out,
            "## Table I: {} from {} ({} held-out rows)\n\nThe network: argmax p({} | evidence), each observed continuous stream {}.\n",
            c.target,
            c.evidence.join(", "),
            c.test_rows,
            c.target,
            if c.soft_headline() {
                "as its states' likelihoods (soft evidence)"
            } else {
                "as its hard state"
            }
        );
        confusion_table(&mut out, &c.classes, &c.network);
        let _ = writeln!(out, "Baseline: {}.\n", c.baseline_name);
        confusion_table(&mut out, &c.classes, &c.baseline);
        where_lost(&mut out, c);
        if let Some(q) = &e.question_check {
            let _ = writeln!(
                out,
                "The validation fold's Σ ln p({} | evidence) over its {} rows, by the network learned without it: hard evidence {:.1}, soft {:.1} (the fold favours {}).\n",
                c.target,
                q.rows,
                q.hard,
                q.soft,
                q.favoured()
            );
        }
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
        let _ = writeln!(
            out,
            "\nShapes: per object, the total-variation distance between the direction maps of each pair of the tasks it affords (p > 0.01), each map normalised to 1, and each map's mean direction z (tools stand on their handle: negative is towards it).\n\n| object | TV by task pair | mean z by task |\n|---|---|---|"
        );
        for o in &a.objects {
            let afforded: Vec<usize> = (0..a.tasks.len()).filter(|&t| o.mass[t] > 0.01).collect();
            let mut tv = Vec::new();
            for (x, &i) in afforded.iter().enumerate() {
                for &j in &afforded[x + 1..] {
                    tv.push(format!(
                        "{}/{}: {:.2}",
                        a.tasks[i], a.tasks[j], o.shape_tv[i][j]
                    ));
                }
            }
            let z: Vec<String> = afforded
                .iter()
                .map(|&t| format!("{}: {:+.2}", a.tasks[t], o.mean_direction_z[t]))
                .collect();
            let _ = writeln!(
                out,
                "| {} | {} | {} |",
                o.object,
                tv.join(", "),
                z.join(", ")
            );
        }
        out.push('\n');
    }
    let _ = writeln!(
        out,
        "## Fig. 1: inducing points with and without the separation prior\n\naway from rows: inducing points more than one lengthscale from every training row.\n\n| stream | M | Q | states used | away from rows | min sep. | mean sep. | mean max resp. | without prior: states used | away from rows | min sep. | mean sep. | mean max resp. | automatic M (M: states used, held-out bound per row ± its paired error) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for s in &e.streams {
        let w = &s.with_prior;
        let wo =
            s.without_prior
                .as_ref()
                .map_or("| – | – | – | – | –".to_string(), |o| {
                    format!(
                        "| {} | {} | {:.3} | {:.3} | {:.3}",
                        o.states_used,
                        o.away_from_rows,
                        o.min_separation,
                        o.mean_separation,
                        o.mean_max_responsibility
                    )
                });
        let auto = s.auto_m.as_ref().map_or("–".to_string(), |a| {
            let pts: Vec<String> = a
                .points
                .iter()
                .map(|p| match (p.held_out, p.held_out_se) {
                    (Some(h), Some(se)) => {
                        format!("{}: {} used, {h:.3} ± {se:.3}", p.m, p.states_used)
                    }
                    _ => format!("{}: {}", p.m, p.states_used),
                })
                .collect();
            format!("**{}** ({})", a.chosen, pts.join(", "))
        });
        // Q, and the exploratory fit's relevances when ARD chose it.
        let q = s.latent_choice.as_ref().map_or(w.q.to_string(), |c| {
            let r: Vec<String> = c.relevance.iter().map(|r| format!("{r:.2}")).collect();
            format!("{} (ARD of {}: {})", w.q, c.explored, r.join(", "))
        });
        let _ = writeln!(
            out,
            "| {} | {} | {q} | {} | {} | {:.3} | {:.3} | {:.3} {wo} | {auto} |",
            s.name,
            w.m,
            w.states_used,
            w.away_from_rows,
            w.min_separation,
            w.mean_separation,
            w.mean_max_responsibility
        );
    }
    let _ = writeln!(
        out,
        "\n## The network's states\n\nInformation: N·I(target; states | the target's other parents) in nats, beside what BIC charges for the edge.\n\n| stream | rule | M | states K | mean max weight | information / edge cost | criterion J by K (J's choice in bold) | then held-out ln p(target \\| evidence) by K (chosen in bold) |\n|---|---|---|---|---|---|---|---|"
    );
    for s in &e.streams {
        let curve = s.states_curve.as_ref().map_or("–".to_string(), |c| {
            curve_cell(c.points.iter().map(|p| (p.k, p.criterion)), c.chosen, 0)
        });
        let target = s.target_curve.as_ref().map_or("–".to_string(), |c| {
            curve_cell(
                c.points.iter().map(|p| (p.k, p.log_likelihood)),
                c.chosen,
                1,
            )
        });
        let info = match (s.target_information, s.target_edge_cost) {
            (Some(i), Some(c)) => format!("{i:.0} / {c:.0}"),
            _ => "–".into(),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {:.3} | {info} | {curve} | {target} |",
            s.name, s.state_rule, s.with_prior.m, s.states, s.states_mean_max_weight
        );
    }
    let aside: Vec<String> = e
        .streams
        .iter()
        .filter(|s| !s.set_aside.is_empty())
        .map(|s| format!("{} ({})", s.name, s.set_aside.join(", ")))
        .collect();
    if !aside.is_empty() {
        let _ = writeln!(
            out,
            "\nColumns constant on the training rows, set aside by their stream's GP-LVM (they carry no information; predictions give them back at their value): {}.",
            aside.join("; ")
        );
    }
    if !e.missing.is_empty() {
        let listed: Vec<String> = e
            .missing
            .iter()
            .map(|m| {
                format!(
                    "{} {} cells ({} rows without any)",
                    m.stream, m.cells, m.unobserved_rows
                )
            })
            .collect();
        let _ = writeln!(
            out,
            "
Missing cells, kept and not imputed: {}. A continuous stream's GP-LVM bound takes each row's observed columns; a stream missing on a row is unobserved there in the network (its CPTs by EM) and in the evidence; rows without the target are not judged. The discretisers are compared as on complete data: each rule's states over a row's observed cells (k-means' distances and centres, the principal component's least-squares score, the states' Gaussians), a stream missing on a row unobserved in every network (CPTs by EM), the density over the test rows that observe every stream.",
            listed.join("; ")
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
    if let Some(h) = st.test_log_likelihood {
        let _ = writeln!(
            out,
            "Mean ln p(row) of the test rows, every stream at its hard state: {:.3} under the learned network, {:.3} under the generator's structure with its CPTs fitted on the same training states — the data prefer the {} by {:.2} nats a row.\n",
            h.learned,
            h.truth,
            if h.learned >= h.truth {
                "learned network"
            } else {
                "generator's structure"
            },
            (h.learned - h.truth).abs()
        );
    }
    if !e.discretisers.is_empty() {
        discretisers_section(&mut out, &e.discretisers);
    }
    if let Some(r) = &e.recovery {
        recovery_section(&mut out, r);
    }
    let times: Vec<String> = seconds
        .iter()
        .map(|(k, v)| format!("{k} {v:.1} s"))
        .collect();
    let _ = writeln!(out, "## Time\n\n{}.", times.join(", "));
    out
}
