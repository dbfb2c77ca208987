//! The method end to end on a small grasp world (seconds): train, evaluate, report; the model
//! saved and loaded answers to the last bit; `latentbn run` and `latentbn infer` as a user
//! calls them, and their one-line errors.

use crate::common::{SMALL, bin, ok_json, refused, scratch, small_config, small_run, small_world};
use latentbn::bn::evidence::Evidence;
use latentbn::pipeline::report::report_json;
use latentbn::pipeline::{PipelineModel, evaluate};
use rand::SeedableRng;
use rand::rngs::StdRng;

#[test]
fn train_evaluate_report_and_reload_to_the_last_bit() {
    let dir = scratch("pipeline-lib");
    let (data, model, e) = small_run(&dir);
    assert_eq!(model.train_rows, data.train_rows().len());

    let c = e.classification.as_ref().unwrap();
    assert_eq!(
        c.classes,
        ["hand-over", "pouring", "tool-use", "dish-washing"]
    );
    let total: usize = c.network.counts.iter().flatten().sum();
    assert_eq!(total, data.manifest.split.test.len());
    assert_eq!(c.baseline.counts.iter().flatten().sum::<usize>(), total);

    // Fig. 2: the tasks an object never has get (almost) no mass; every object's heat sums to 1.
    let a = e.affordance.as_ref().unwrap();
    assert_eq!(a.objects.len(), 12);
    assert!(
        a.by_class["glass"]["tool-use"] < 0.05,
        "{:?}",
        a.by_class["glass"]
    );
    for class in ["hammer", "screwdriver"] {
        assert!(a.by_class[class]["pouring"] < 0.05 && a.by_class[class]["dish-washing"] < 0.05);
    }
    for o in &a.objects {
        let s: f64 = o.heat.iter().flatten().sum();
        assert!((s - 1.0).abs() < 1e-9, "{}: {s}", o.object);
        assert!((o.mass.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
    // Fig. 1: both fits per continuous stream, M chosen among the candidates.
    assert_eq!(e.streams.len(), 9);
    for s in &e.streams {
        let auto = s.auto_m.as_ref().unwrap();
        assert!([3, 5].contains(&auto.chosen) && s.with_prior.m == auto.chosen);
        assert_eq!(s.without_prior.as_ref().unwrap().m, auto.chosen);
        assert!(s.with_prior.states_used <= s.with_prior.m);
        // The network's states: merged components, K chosen among the candidates up to M by
        // the largest criterion J, then for an evidence stream (A, O) by the largest held-out
        // ln p(task | A, O), ties to J's K; that K is the network's number of states. A
        // one-column stream (cvex, fvol) keeps every component: K = M, its only candidate.
        let curve = s.states_curve.as_ref().unwrap();
        let ks: Vec<usize> = curve.points.iter().map(|p| p.k).collect();
        let spec = data.manifest.streams.iter().find(|x| x.name == s.name);
        let want: Vec<usize> = if spec.unwrap().columns.len() == 1 {
            vec![auto.chosen]
        } else {
            [2, 3, 4]
                .into_iter()
                .filter(|&k| k <= auto.chosen)
                .collect()
        };
        assert_eq!(ks, want, "{}", s.name);
        // The largest J, ties (within rounding) to fewer states.
        let top = curve
            .points
            .iter()
            .map(|p| p.criterion)
            .fold(f64::MIN, f64::max);
        let best = curve
            .points
            .iter()
            .find(|p| p.criterion >= top - 1e-9 * top.abs().max(1.0))
            .unwrap();
        assert_eq!(curve.chosen, best.k, "{}", s.name);
        // The question sets an evidence stream's K from every candidate: the largest held-out
        // ln p(task | A, O) of those at J's K or more (ties to fewer states), or one of fewer
        // states than J's with a larger one still (by two standard errors of its rows, which
        // the curve's sums do not show).
        match (&s.target_curve, s.group.as_str()) {
            (None, "A" | "O") if want.len() < 2 => {
                assert_eq!(s.states, best.k, "{}", s.name)
            }
            (Some(t), "A" | "O") => {
                assert_eq!(t.target, "task");
                let ks: Vec<usize> = t.points.iter().map(|p| p.k).collect();
                assert_eq!(ks, want, "{}", s.name);
                let ll = |k: usize| t.points.iter().find(|p| p.k == k).unwrap().log_likelihood;
                let top = ks
                    .iter()
                    .filter(|&&k| k >= best.k)
                    .map(|&k| ll(k))
                    .fold(f64::MIN, f64::max);
                let tied = |k: usize| ll(k) >= top - 1e-9 * top.abs().max(1.0);
                let refined = ks
                    .iter()
                    .copied()
                    .find(|&k| k >= best.k && tied(k))
                    .unwrap();
                assert_eq!(t.chosen, s.states, "{}", s.name);
                if t.chosen < best.k {
                    assert!(ll(t.chosen) > top, "{}: {t:?}", s.name);
                } else {
                    assert_eq!(t.chosen, refined, "{}", s.name);
                }
                assert!(top < 0.0, "{}: {top}", s.name);
            }
            (None, "C") => assert_eq!(s.states, best.k, "{}", s.name),
            (t, g) => panic!("{} (group {g}): target curve {t:?}", s.name),
        }
        assert_eq!(s.state_rule, "merged");
        let v = model.stream(&s.name).unwrap();
        assert_eq!(model.network.vars[v].card(), s.states);
        assert!((0.0..=1.0).contains(&s.states_mean_max_weight));
        let (info, cost) = (s.target_information.unwrap(), s.target_edge_cost.unwrap());
        assert!(info >= -1e-9 && cost > 0.0, "{}: {info} {cost}", s.name);
    }
    assert!(e.structure.shd.is_some());
    // The structure's held-out likelihood: the learned network's mean ln p(row) over the test
    // rows is the chain rule of the junction tree's posteriors, ln p(x₁) + ln p(x₂ | x₁) + …,
    // with every stream at the state its evidence maps to.
    let held = e.structure.test_log_likelihood.unwrap();
    assert!(held.truth.is_finite() && held.truth < 0.0, "{held:?}");
    let test = &data.manifest.split.test;
    let states: Vec<Vec<usize>> = (0..model.streams.len())
        .map(|s| match &data.values[s] {
            latentbn::dataset::StreamValues::Discrete(v) => {
                test.iter().map(|&r| v[r] as usize).collect()
            }
            latentbn::dataset::StreamValues::Continuous(_) => {
                let rows = latentbn::pipeline::discrete::rows_of(&data, s, test);
                model.assign(s, rows.as_ref()).unwrap().hard
            }
        })
        .collect();
    let chain: f64 = (0..test.len())
        .map(|i| {
            let mut evidence = Vec::new();
            let mut ln_p = 0.0;
            for (s, column) in states.iter().enumerate() {
                ln_p += model.posterior(&evidence, s).unwrap()[column[i]].ln();
                evidence.push((s, Evidence::Hard(column[i])));
            }
            ln_p
        })
        .sum::<f64>()
        / test.len() as f64;
    assert!(
        (chain - held.learned).abs() < 1e-9 * chain.abs(),
        "{chain} {held:?}"
    );
    // Table I beside what bounds it: soft evidence, the true structure over the same states,
    // the tutor's ceiling, and four networks by other scores, all on the same test rows.
    for c in [
        c.network_soft.as_ref().unwrap(),
        c.true_structure.as_ref().unwrap(),
    ] {
        assert_eq!(c.counts.iter().flatten().sum::<usize>(), total);
        assert!(c.mean_log_likelihood.unwrap() < 0.0);
    }
    // Soft evidence is each state's likelihood p(x | s), not its weight p(s | x): up to one
    // factor per row, the density at the row of the state's own conditional mixture (eq. 9
    // with all of μ on the state). The weight would count the state's prior twice.
    for m in model.models.iter().flatten().filter(|m| m.states.is_some()) {
        let mean = m.gplvm.params.x_mean.as_ref();
        let (n, q, k) = (mean.nrows().min(25), mean.ncols(), m.k());
        let mean = mean.subrows(0, n);
        let a = m.assign_latent(mean, faer::Mat::<f64>::zeros(n, q).as_ref());
        let likelihood = m.state_likelihoods(&a);
        for i in 0..n {
            let x: Vec<f64> = (0..q).map(|j| mean[(i, j)]).collect();
            let density: Vec<f64> = (0..k)
                .map(|s| {
                    let mu: Vec<f64> = (0..k).map(|t| f64::from(u8::from(t == s))).collect();
                    m.mixture.log_density(&m.component_weights(&mu), &x).exp()
                })
                .collect();
            let row: Vec<f64> = (0..k).map(|s| likelihood[(i, s)]).collect();
            let ratio = row.iter().sum::<f64>() / density.iter().sum::<f64>();
            for s in 0..k {
                assert!(
                    (row[s] - ratio * density[s]).abs() <= 1e-9 * row.iter().sum::<f64>(),
                    "{row:?} {density:?}"
                );
            }
        }
    }
    // The network on its own training rows: each row's evidence streams at the states the
    // model gave them (continuous ones from their fitted q(x)), its argmax against the label.
    let train_rows = data.train_rows();
    let (target, evidence) = model.config.evaluate.question(&model.streams).unwrap();
    let train_states: Vec<Vec<usize>> = (0..model.streams.len())
        .map(|s| match (&data.values[s], &model.models[s]) {
            (latentbn::dataset::StreamValues::Discrete(v), _) => {
                train_rows.iter().map(|&r| v[r] as usize).collect()
            }
            (_, Some(m)) => m.assign_training().hard,
            (_, None) => unreachable!(),
        })
        .collect();
    let mut in_sample = vec![vec![0usize; c.classes.len()]; c.classes.len()];
    for i in 0..train_rows.len() {
        let e: Vec<(usize, Evidence)> = evidence
            .iter()
            .map(|&s| (s, Evidence::Hard(train_states[s][i])))
            .collect();
        let p = model.posterior(&e, target).unwrap();
        let best = (0..p.len()).fold(0, |b, k| if p[k] > p[b] { k } else { b });
        in_sample[train_states[target][i]][best] += 1;
    }
    let training = c.training_rows.as_ref().unwrap();
    assert_eq!(training.counts, in_sample);
    assert!(training.mean_log_likelihood.unwrap() < 0.0);
    let ceiling = c.ceiling.as_ref().unwrap();
    assert_eq!(
        ceiling,
        &data.manifest.ceiling.as_ref().unwrap().accuracy_per_state
    );
    let rules: Vec<&str> = c.variants.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(
        rules,
        [
            "BIC",
            "BDeu, ess by marginal likelihood",
            "BIC, tree CPTs",
            "the model's (score by held-out log-likelihood)"
        ]
    );
    // The model's score is chosen by held-out log-likelihood (`score = "auto"`): the last
    // variant is the model's own network, with the same answers, its CPT rows tied as its
    // score ties them.
    let own = &c.variants[3];
    assert_eq!(own.confusion, c.network);
    assert_eq!(own.test_log_likelihood, Some(held.learned));
    assert!(
        c.variants
            .iter()
            .all(|v| v.test_log_likelihood.unwrap() < 0.0)
    );
    assert!(
        model.search.contains(&own.score),
        "{} / {}",
        model.search,
        own.score
    );
    assert_eq!(
        model.rows == latentbn::bn::estimate::Rows::Tree,
        own.score == "bic-tree"
    );
    // Tables or trees, weighed by the validation fold's ln p(task | A, O): the model is the
    // pipeline with the larger, and a tree pipeline's score is BIC-tree.
    let weighed = model
        .search
        .split_once("tables or trees by held-out ln p(task | evidence): ")
        .expect(&model.search)
        .1;
    let (tables, trees) = weighed.split_once(" / ").unwrap();
    let (tables, trees): (f64, f64) = (tables.parse().unwrap(), trees.parse().unwrap());
    assert!(tables < 0.0 && trees < 0.0, "{weighed}");
    if trees > tables {
        assert_eq!(own.score, "bic-tree");
    }
    // Fig. 2's shapes: total variation is symmetric, 0 on the diagonal, within [0, 1].
    for o in &a.objects {
        for i in 0..4 {
            assert!(o.shape_tv[i][i].abs() < 1e-12);
            for j in 0..4 {
                assert!((o.shape_tv[i][j] - o.shape_tv[j][i]).abs() < 1e-12);
                assert!((-1e-12..=1.0 + 1e-12).contains(&o.shape_tv[i][j]));
            }
            assert!(o.mean_direction_z[i].abs() <= 1.0);
        }
    }

    let report = report_json(&e, &[("total".into(), 1.0)]);
    for key in [
        "confusion",
        "tasks",
        "accuracy_per_task",
        "baseline_accuracy_per_task",
        "affordance",
        "streams",
        "edges",
        "shd",
        "structure_test_log_likelihood",
        "seconds",
        "ceiling_accuracy_per_task",
        "soft_evidence",
        "true_structure",
        "training_rows",
        "variants",
        "affordance_shape_tv",
    ] {
        assert!(!report[key].is_null(), "report lacks {key}");
    }

    // Saved and loaded: the same answers, bit for bit.
    let path = dir.join("model.json");
    model.save(&path).unwrap();
    let back = PipelineModel::load(&path).unwrap();
    let upos = model.stream("upos").unwrap();
    let evidence = vec![
        (model.stream("obcl").unwrap(), Evidence::Hard(5)),
        (model.stream("task").unwrap(), Evidence::Hard(1)),
    ];
    let p = model.posterior(&evidence, upos).unwrap();
    assert_eq!(p, back.posterior(&evidence, upos).unwrap());
    let d1 = model
        .decode(upos, &p, 20, &mut StdRng::seed_from_u64(3))
        .unwrap();
    let d2 = back
        .decode(upos, &p, 20, &mut StdRng::seed_from_u64(3))
        .unwrap();
    assert_eq!(d1.mean, d2.mean);
    assert_eq!(d1.variance, d2.variance);
    assert_eq!(evaluate(&back, &data).unwrap(), e);

    // The density of an observation: higher at a decoded sample's mean than far away, and
    // the same estimate from the reloaded model.
    let near: Vec<f64> = (0..3).map(|j| d1.mean[(0, j)]).collect();
    // Three object heights away (upos is in object heights).
    let far = [near[0] + 3.0, near[1] - 3.0, near[2] + 3.0];
    let at = |m: &PipelineModel, y: &[f64]| {
        m.log_density(upos, &p, y, 200, &mut StdRng::seed_from_u64(9))
            .unwrap()
    };
    assert!(at(&model, &near) > at(&model, &far) + 10.0);
    assert!(at(&model, &near).is_finite());
    assert_eq!(at(&model, &near), at(&back, &near));

    // A truncated or other-version model file is refused with a clear message.
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    let err = PipelineModel::load(&path).unwrap_err().to_string();
    assert!(err.contains("not a latentbn pipeline model file"), "{err}");
    std::fs::write(&path, text.replacen("\"version\":1", "\"version\":7", 1)).unwrap();
    let err = PipelineModel::load(&path).unwrap_err().to_string();
    assert!(err.contains("pipeline model file version 7"), "{err}");
}

#[test]
fn run_and_infer_from_the_command_line() {
    let dir = scratch("pipeline-cli");
    small_world(&dir.join("data"));
    let config = small_config(&dir);
    let out = dir.join("run");
    let r = bin()
        .args(["run", "--json", "--no-figures", "--data"])
        .arg(dir.join("data"))
        .arg("--out")
        .arg(&out)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(report["confusion"].as_array().unwrap().len(), 4);
    for f in [
        "model.json",
        "evaluation.json",
        "report.json",
        "report.md",
        "states.csv",
        "network.bif",
        "network.graphml",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Table I") && md.contains("## Fig. 1"));
    // The network written for other tools is the model's, to the last bit.
    let model = latentbn::pipeline::PipelineModel::load(&out.join("model.json")).unwrap();
    let bif = latentbn::bn::bif::read_bif(&out.join("network.bif")).unwrap();
    assert_eq!(
        (&bif.parents, &bif.cpts),
        (&model.network.parents, &model.network.cpts)
    );
    let graphml = std::fs::read_to_string(out.join("network.graphml")).unwrap();
    let edges: usize = model.network.parents.iter().map(Vec::len).sum();
    assert_eq!(graphml.matches("<edge ").count(), edges);

    // The training rows placed anew with the run's fitted models (as a shard of rows would
    // be) get the states the fits gave them, but for a few near a boundary.
    let shard = dir.join("shard.csv");
    let v = ok_json(
        &bin()
            .args(["states", "--json", "--rows", "train", "--model"])
            .arg(&out)
            .arg("--data")
            .arg(dir.join("data"))
            .arg("--out")
            .arg(&shard)
            .output()
            .unwrap(),
    );
    let ours = std::fs::read_to_string(&shard).unwrap();
    let run = std::fs::read_to_string(out.join("states.csv")).unwrap();
    assert_eq!(ours.lines().next(), run.lines().next());
    assert_eq!(
        v["rows"].as_u64().unwrap() as usize + 1,
        run.lines().count()
    );
    let cells = |t: &str| -> Vec<String> {
        t.lines()
            .skip(1)
            .flat_map(|l| l.split(',').map(String::from).collect::<Vec<_>>())
            .collect()
    };
    let (a, b) = (cells(&ours), cells(&run));
    let same = a.iter().zip(&b).filter(|(x, y)| x == y).count();
    assert!(
        same as f64 >= 0.95 * b.len() as f64,
        "{same} of {} cells agree",
        b.len()
    );
    // Another data set's streams are refused, naming the difference.
    let other = dir.join("other");
    let g = bin()
        .args(["streams", "generate", "--rows", "60", "--out"])
        .arg(&other)
        .output()
        .unwrap();
    assert!(g.status.success());
    let r = bin()
        .args(["states", "--model"])
        .arg(&out)
        .arg("--data")
        .arg(&other)
        .arg("--out")
        .arg(dir.join("no.csv"))
        .output()
        .unwrap();
    refused(&r, "where the model has");
    assert!(!dir.join("no.csv").exists());

    let r = bin()
        .args(["infer", "--json", "--model"])
        .arg(&out)
        .args([
            "--evidence",
            "obcl=mug,task=pouring",
            "--target",
            "upos",
            "--samples",
            "5",
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let p: f64 = v["posterior"]
        .as_object()
        .unwrap()
        .values()
        .map(|x| x.as_f64().unwrap())
        .sum();
    assert!((p - 1.0).abs() < 1e-9);
    assert_eq!(v["samples"].as_array().unwrap().len(), 5);
    assert_eq!(v["samples"][0].as_array().unwrap().len(), 3);
    assert!(v["variance"][0][0].as_f64().unwrap() > 0.0);
    let r = bin()
        .args(["infer", "--json", "--model"])
        .arg(&out)
        .args([
            "--evidence",
            "obcl=mug",
            "--target",
            "upos",
            "--samples",
            "0",
            "--at",
            "0.0:0.0:0.05",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert!(v["log_density"].as_f64().unwrap().is_finite(), "{v}");
    // Soft evidence, a likelihood per state: one-hot on mug is the hard evidence mug, and a
    // likelihood of the wrong length is one line naming it.
    let posterior = |flag: &str, spec: &str| {
        let r = bin()
            .args(["infer", "--json", "--model"])
            .arg(&out)
            .args([flag, spec, "--target", "task", "--samples", "0"])
            .output()
            .unwrap();
        let v = ok_json(&r);
        let p: Vec<f64> = (v["posterior"].as_object().unwrap().values())
            .map(|x| x.as_f64().unwrap())
            .collect();
        p
    };
    let model = PipelineModel::load(&out.join("model.json")).unwrap();
    let obcl = model.stream("obcl").unwrap();
    let mug = model.state(obcl, "mug").unwrap();
    let one_hot: Vec<String> = (0..model.network.vars[obcl].card())
        .map(|k| if k == mug { "1" } else { "0" }.to_string())
        .collect();
    let soft = posterior("--soft", &format!("obcl={}", one_hot.join(":")));
    let hard = posterior("--evidence", "obcl=mug");
    assert!(
        soft.iter().zip(&hard).all(|(a, b)| (a - b).abs() < 1e-12),
        "{soft:?} {hard:?}"
    );
    let r = bin()
        .args(["infer", "--model"])
        .arg(&out)
        .args(["--soft", "obcl=0.5:0.5", "--target", "task"])
        .output()
        .unwrap();
    refused(&r, "'obcl': 2 values for");
    // An observed vector is evidence too.
    let r = bin()
        .args(["infer", "--json", "--model"])
        .arg(&out)
        .args([
            "--evidence",
            "obcl=hammer,upos=0.0:0.02:0.1",
            "--target",
            "task",
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // A coordinate not observed (NA) leaves the vector's other coordinates as evidence;
    // one with none observed is refused.
    let ask = |upos: &str| {
        bin()
            .args(["infer", "--json", "--model"])
            .arg(&out)
            .args([
                "--evidence",
                &format!("obcl=hammer,upos={upos}"),
                "--target",
                "task",
            ])
            .output()
            .unwrap()
    };
    let r = ask("0.0:NA:0.1");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let p: f64 = (v["posterior"].as_object().unwrap().values())
        .map(|x| x.as_f64().unwrap())
        .sum();
    assert!((p - 1.0).abs() < 1e-9, "{v}");
    assert_eq!(ask("NA:NA:NA").status.code(), Some(2));

    let r2 = dir.join("r2");
    let bad = [
        (
            vec![
                "infer",
                "--model",
                out.to_str().unwrap(),
                "--evidence",
                "obcl=spoon",
                "--target",
                "task",
            ],
            "'spoon' is not a state of stream 'obcl'",
        ),
        (
            vec![
                "infer",
                "--model",
                out.to_str().unwrap(),
                "--evidence",
                "colour=red",
                "--target",
                "task",
            ],
            "no stream is called 'colour'",
        ),
        (
            vec![
                "infer",
                "--model",
                out.to_str().unwrap(),
                "--evidence",
                "upos=1:2",
                "--target",
                "task",
            ],
            "stream 'upos' has 3 columns, the observation has 2 values",
        ),
        (
            vec![
                "infer",
                "--model",
                out.to_str().unwrap(),
                "--evidence",
                "task=pouring",
                "--target",
                "task",
            ],
            "both the target and observed",
        ),
        (
            vec!["infer", "--model", "/nonexistent/run", "--target", "task"],
            "cannot read",
        ),
        (
            vec![
                "run",
                "--data",
                "/nonexistent/data",
                "--out",
                r2.to_str().unwrap(),
            ],
            "/nonexistent/data/streams.json: cannot read",
        ),
    ];
    for (args, needle) in bad {
        let r = bin().args(&args).output().unwrap();
        refused(&r, needle);
    }
    assert!(
        !r2.exists(),
        "a run on missing data left its output directory"
    );
    std::fs::write(&config, "[gplvm]\ninducing = 1\n").unwrap();
    let r = bin()
        .args(["run", "--data"])
        .arg(dir.join("data"))
        .arg("--out")
        .arg(dir.join("r3"))
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    refused(&r, "small.toml: gplvm.inducing must be at least 2");
}

#[test]
fn training_in_the_background_cancels_within_a_second() {
    use latentbn::pipeline::worker::{Report, Worker};
    use latentbn::pipeline::{Event, PipelineConfig, train};
    use std::time::{Duration, Instant};
    let dir = scratch("pipeline-worker");
    let data = small_world(&dir.join("data"));
    // The default configuration: long enough that the cancel lands mid-fit.
    let config = PipelineConfig::default();
    let mut w: Worker<String, usize> = Worker::spawn(move |ctx| {
        let model = train(&data, &config, &|e| match e {
            Event::Iteration { stream, iter, .. } => ctx.send(format!("{stream} {iter}")),
            _ => ctx.flow(),
        })
        .map_err(|e| e.to_string())?;
        Ok(model.train_rows)
    });
    let mut iterations = 0;
    while iterations < 20 {
        match w.wait(Duration::from_secs(30)).expect("training reports") {
            Report::Event(_) => iterations += 1,
            other => panic!("training ended early: {other:?}"),
        }
    }
    let t = Instant::now();
    assert!(
        w.stop(Duration::from_secs(1)),
        "the worker did not stop within 1 s"
    );
    let mut last = None;
    while let Some(r) = w.poll() {
        last = Some(r);
    }
    assert!(matches!(last, Some(Report::Cancelled)), "{last:?}");
    assert!(t.elapsed() < Duration::from_secs(1), "{:?}", t.elapsed());
}

#[test]
fn retraining_one_stream_keeps_the_others_and_relearns_the_network() {
    use latentbn::pipeline::{PipelineConfig, Refit, TrainError, retrain_stream};
    use std::ops::ControlFlow;
    let dir = scratch("pipeline-retrain");
    let (data, model, _) = small_run(&dir);
    let mut config = PipelineConfig::load(&small_config(&dir)).unwrap();
    config.stream_overrides_mut("fcfg").inducing = Some(7);
    config.stream_overrides_mut("fcfg").states = Some(6);
    // A K fixed for a stream that is not retrained holds too: its only candidate.
    let u = model.stream("upos").unwrap();
    let upos_k = if model.models[u].as_ref().unwrap().k() == 2 {
        3
    } else {
        2
    };
    config.stream_overrides_mut("upos").states = Some(upos_k);
    let go = |_: latentbn::pipeline::Event<'_>| ControlFlow::Continue(());
    let new = retrain_stream(&data, &config, &model, "fcfg", Refit::Fresh, &go).unwrap();
    let s = new.stream("fcfg").unwrap();
    let m = new.models[s].as_ref().unwrap();
    assert_eq!(m.gplvm.params.m(), 7);
    assert!(m.auto_m.is_none(), "M was fixed: no automatic choice");
    assert_eq!(
        (m.k(), new.network.vars[s].card()),
        (6, 6),
        "K was fixed at 6"
    );
    assert_eq!(
        m.states
            .as_ref()
            .unwrap()
            .curve
            .as_ref()
            .unwrap()
            .points
            .len(),
        1
    );
    let mu = new.models[u].as_ref().unwrap();
    let curve = mu.states.as_ref().unwrap().curve.as_ref().unwrap();
    assert_eq!((mu.k(), curve.points.len()), (upos_k, 1), "{curve:?}");
    for (k, (a, b)) in model.models.iter().zip(&new.models).enumerate() {
        if k == s {
            continue;
        }
        match (a, b) {
            (Some(a), Some(b)) => {
                assert!(
                    a.gplvm.params.x_mean == b.gplvm.params.x_mean
                        && a.gplvm.params.z == b.gplvm.params.z,
                    "stream {k} changed"
                );
                // A stream the retrain leaves alone keeps its states and their curves.
                if k != u {
                    assert_eq!(a.states, b.states, "stream {k}'s states changed");
                }
            }
            (None, None) => {}
            _ => panic!("stream {k} changed kind"),
        }
    }
    // The network is learned again over the new states: fcfg's CPT has 6 entries per row.
    let rows: usize = new.network.parents[s]
        .iter()
        .map(|&p| new.network.vars[p].card())
        .product();
    assert_eq!(new.network.cpts[s].len(), 6 * rows);
    assert!(matches!(
        retrain_stream(&data, &config, &model, "task", Refit::Fresh, &go),
        Err(TrainError::UnknownStream(_))
    ));
}

/// The explorer's warm retrain: the stream's GP-LVM starts from its current fit (its latent
/// dimension kept, its inducing points resized) and is ready without the comparison fit, which
/// `complete_stream` adds afterwards — the very fit a fresh retrain makes, since that fit does
/// not depend on the warm one.
#[test]
fn a_warm_retrain_starts_from_the_current_fit_and_the_comparison_follows() {
    use latentbn::pipeline::{PipelineConfig, Refit, complete_stream, retrain_stream};
    use std::ops::ControlFlow;
    let dir = scratch("pipeline-warm");
    let (data, model, _) = small_run(&dir);
    let mut config = PipelineConfig::load(&small_config(&dir)).unwrap();
    let s = model.stream("fcfg").unwrap();
    let old = &model.models[s].as_ref().unwrap().gplvm;
    let m = old.params.m() + 2;
    config.stream_overrides_mut("fcfg").inducing = Some(m);
    let go = |_: latentbn::pipeline::Event<'_>| ControlFlow::Continue(());
    let mut warm = retrain_stream(&data, &config, &model, "fcfg", Refit::Warm, &go).unwrap();
    let fresh = retrain_stream(&data, &config, &model, "fcfg", Refit::Fresh, &go).unwrap();
    let (w, f) = (
        warm.models[s].as_ref().unwrap(),
        fresh.models[s].as_ref().unwrap(),
    );
    assert_eq!(w.gplvm.params.m(), m);
    assert_eq!(w.gplvm.params.q(), old.params.q());
    assert_eq!(
        w.latent_choice,
        model.models[s].as_ref().unwrap().latent_choice
    );
    // Warm: the first bound is at least the old optimum's (more inducing points), far above
    // a fresh fit's PCA start.
    assert!(w.gplvm.fit.trace[0] >= old.fit.elbo - 1e-9 * old.fit.elbo.abs());
    assert!(w.gplvm.fit.trace[0] > f.gplvm.fit.trace[0]);
    assert!(w.without_prior_model.is_none() && w.without_prior.is_none());
    assert!(f.without_prior_model.is_some());
    // The network is learned over the warm states.
    let k = warm.network.vars[s].card();
    assert_eq!(k, w.k());
    complete_stream(&data, &config, &mut warm, "fcfg", &go).unwrap();
    let w = warm.models[s].as_ref().unwrap();
    assert_eq!(
        w.without_prior_model.as_ref().unwrap().params,
        f.without_prior_model.as_ref().unwrap().params
    );
    assert_eq!(w.without_prior, f.without_prior);
    // Completing changes nothing the network or the states read.
    assert_eq!(warm.network.vars[s].card(), k);
    // A stream that is not the data's is refused.
    assert!(complete_stream(&data, &config, &mut warm, "task", &go).is_err());
}

/// `auto_m.criterion = "held-out"`: every candidate carries its held-out bound per row and the
/// paired error to the best, the chosen M is the smallest within that error of the best (the
/// one-standard-error rule), the stream is fitted at it, and the report shows the curve.
#[test]
fn the_held_out_sweep_takes_the_smallest_m_within_an_error_of_the_best() {
    let dir = scratch("held-out-m");
    let data = small_world(&dir.join("data"));
    let text = SMALL.replace(
        "[auto_m]\nenabled = true\ncandidates = [3, 5]",
        "[auto_m]\nenabled = true\ncriterion = \"held-out\"\ncandidates = [3, 5, 8]",
    );
    assert_ne!(text, SMALL);
    let path = dir.join("held-out.toml");
    std::fs::write(&path, text).unwrap();
    let config = latentbn::pipeline::PipelineConfig::load(&path).unwrap();
    let model = latentbn::pipeline::train(&data, &config, &|_| std::ops::ControlFlow::Continue(()))
        .unwrap();
    let mut chose = Vec::new();
    for (spec, m) in data.manifest.streams.iter().zip(&model.models) {
        let Some(m) = m else { continue };
        let curve = m.auto_m.as_ref().unwrap();
        assert!(curve.held_out(), "{}", spec.name);
        let ms: Vec<usize> = curve.points.iter().map(|p| p.m).collect();
        assert_eq!(ms, [3, 5, 8], "{}", spec.name);
        let best = (curve.points.iter())
            .map(|p| p.held_out.unwrap())
            .fold(f64::MIN, f64::max);
        let first = (curve.points.iter())
            .find(|p| best - p.held_out.unwrap() <= p.held_out_se.unwrap())
            .unwrap();
        assert_eq!(curve.chosen, first.m, "{}: {:?}", spec.name, curve.points);
        assert_eq!(m.gplvm.params.m(), curve.chosen, "{}", spec.name);
        // The best candidate's error against itself is 0; the others' are positive.
        for p in &curve.points {
            let se = p.held_out_se.unwrap();
            assert!(
                se >= 0.0 && (se == 0.0) == (p.held_out == Some(best)),
                "{p:?}"
            );
        }
        chose.push(curve.chosen);
    }
    assert!(!chose.is_empty());
    let e = evaluate(&model, &data).unwrap();
    let md = latentbn::pipeline::report::report_markdown(&e, &[]);
    assert!(
        md.contains("held-out bound per row ± its paired error"),
        "{md}"
    );
    let shown = format!("**{}** (3: ", chose[0]);
    assert!(
        md.contains(&shown) && md.contains(" used, ") && md.contains(" ± "),
        "{md}"
    );
}

/// Every run asks its question of the validation fold with hard and with soft evidence: the
/// hard sum is the one the pipelines were weighed by (tables or trees, in the search line),
/// the soft one is over the same rows, and the report carries both and the favoured one.
#[test]
fn the_question_is_asked_of_the_validation_fold_both_ways() {
    let dir = scratch("question-check");
    let (_, model, e) = small_run(&dir);
    let q = model.question_check.as_ref().expect("a question");
    assert!(q.rows > 0 && q.hard < 0.0 && q.soft < 0.0, "{q:?}");
    let weighed = format!("{:.1}", q.hard);
    assert!(
        model.search.contains("tables or trees by held-out") && model.search.contains(&weighed),
        "{weighed} not in {}",
        model.search
    );
    assert_eq!(e.question_check.as_ref(), Some(q));
    let report = report_json(&e, &[]);
    assert_eq!(report["question_check"]["favoured"], q.favoured());
    assert_eq!(report["question_check"]["rows"], q.rows);
}

/// `evaluate.evidence`: Table I, the networks it is compared with, the discretisers' model row
/// and an observed vector take hard states or the states' likelihoods; "auto" (the default)
/// takes what the validation fold favours; the other column stays in the report.
#[test]
fn the_question_takes_the_evidence_the_validation_fold_favours() {
    use latentbn::pipeline::config::QuestionEvidence;
    let dir = scratch("question-evidence");
    let (data, model, e) = small_run(&dir);
    let q = model.question_check.clone().expect("a question");
    let c = e.classification.as_ref().unwrap();
    assert_eq!(c.soft_headline(), q.favoured() == "soft");
    assert_eq!(e.discretisers[0].accuracy, Some(c.network.accuracy));
    let by = |mode| {
        let mut m = model.clone();
        m.config.evaluate.evidence = mode;
        let e = evaluate(&m, &data).unwrap();
        (m, e)
    };
    let (soft_m, soft_e) = by(QuestionEvidence::Soft);
    let (hard_m, hard_e) = by(QuestionEvidence::Hard);
    let (cs, ch) = (
        soft_e.classification.as_ref().unwrap(),
        hard_e.classification.as_ref().unwrap(),
    );
    assert_eq!(&cs.network, ch.network_soft.as_ref().unwrap());
    assert_eq!(cs.hard(), &ch.network);
    assert!(cs.soft_headline() && !ch.soft_headline());
    assert_eq!(soft_e.discretisers[0].accuracy, Some(cs.network.accuracy));
    assert_eq!(hard_e.discretisers[0].accuracy, Some(ch.network.accuracy));
    let report = report_json(&soft_e, &[]);
    assert_eq!(report["question_evidence"], "soft");
    assert_eq!(report["hard_evidence"]["accuracy"], ch.network.accuracy);
    // An observed vector: its state's index, or a likelihood per state.
    let s = (0..data.manifest.streams.len())
        .find(|&s| soft_m.is_continuous(s))
        .unwrap();
    let d = data.manifest.streams[s].columns.len();
    let latentbn::dataset::StreamValues::Continuous(v) = &data.values[s] else {
        unreachable!()
    };
    let x = &v[..d];
    let k = soft_m.network.vars[s].card();
    match (
        soft_m.observed(s, x).unwrap(),
        hard_m.observed(s, x).unwrap(),
    ) {
        (Evidence::Virtual(l), Evidence::Hard(state)) => {
            assert_eq!(l.len(), k);
            assert!(state < k && l[state] > 0.0, "{l:?} {state}");
        }
        other => panic!("{other:?}"),
    }
}

/// The numbers of states chosen again from partitions' levels (`restate_network`): over the
/// run's own training rows at their fitted q(x), each counted once, every stream's K and the
/// network are the run's (no question refines them here) — whatever K the model held before;
/// and over the training rows placed in two partitions, whose distinct rows and sums are
/// added, the choice is the one made over the same rows placed as one partition.
#[test]
fn numbers_of_states_chosen_again_from_partitions_are_the_runs() {
    use latentbn::pipeline::partition::{
        LevelTable, PartitionLevels, level_ks, partition_levels, training_levels,
    };
    use latentbn::pipeline::{PipelineConfig, restate_network, train};
    use std::collections::BTreeMap;
    use std::ops::ControlFlow;
    let dir = scratch("restate");
    let data = small_world(&dir.join("data"));
    let path = dir.join("restate.toml");
    let text = SMALL.replace("count = 3\n", "count = 3\nrefine = false\n");
    std::fs::write(&path, text).unwrap();
    let config = PipelineConfig::load(&path).unwrap();
    let model = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap();
    let ks = |m: &PipelineModel| -> Vec<usize> {
        m.models
            .iter()
            .map(|s| s.as_ref().map_or(0, |s| s.k()))
            .collect()
    };
    let once = |l: &PartitionLevels| LevelTable {
        states: l.states.clone(),
        counts: vec![1.0; l.rows],
        sums: l.sums.clone(),
    };
    let own = training_levels(&model, &data);
    assert!(
        own.columns > model.streams.len(),
        "candidate levels: {}",
        own.columns
    );
    // The model with every stream whose K is chosen at another K.
    let mut other = model.clone();
    let chosen = level_ks(&model);
    for (m, ks) in other.models.iter_mut().zip(&chosen) {
        if let (Some(s), false) = (m.as_mut().and_then(|m| m.states.as_mut()), ks.is_empty()) {
            s.k = if s.k == ks[0] { ks[1] } else { ks[0] };
        }
    }
    assert_ne!(ks(&other), ks(&model));
    for from in [&model, &other] {
        let again = restate_network(from, &once(&own)).unwrap();
        assert_eq!(ks(&again), ks(&model));
        assert_eq!(again.network.parents, model.network.parents);
        assert_eq!(again.network.cpts, model.network.cpts);
    }
    // Two partitions of placed rows against one.
    let rows = data.train_rows();
    let whole = partition_levels(&model, &data, &rows).unwrap();
    let (a, b) = rows.split_at(rows.len() / 3);
    let parts = [a, b].map(|p| partition_levels(&model, &data, p).unwrap());
    let mut table: BTreeMap<Vec<i16>, f64> = BTreeMap::new();
    for p in &parts {
        for row in p.states.chunks(p.columns) {
            *table.entry(row.to_vec()).or_default() += 1.0;
        }
    }
    assert!(
        table.len() < rows.len(),
        "{} distinct of {}",
        table.len(),
        rows.len()
    );
    let sums: Vec<f64> = (0..whole.sums.len())
        .map(|i| parts[0].sums[i] + parts[1].sums[i])
        .collect();
    for (x, y) in sums.iter().zip(&whole.sums) {
        assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{x} against {y}");
    }
    let merged = LevelTable {
        states: table.keys().flatten().copied().collect(),
        counts: table.values().copied().collect(),
        sums,
    };
    let (from_parts, from_whole) = (
        restate_network(&model, &merged).unwrap(),
        restate_network(&model, &once(&whole)).unwrap(),
    );
    assert_eq!(ks(&from_parts), ks(&from_whole));
    assert_eq!(from_parts.network.parents, from_whole.network.parents);
    assert_eq!(from_parts.train_rows, rows.len());
    // A table of another model's levels is refused by name.
    let short = LevelTable {
        sums: merged.sums[1..].to_vec(),
        ..merged.clone()
    };
    let e = restate_network(&model, &short).unwrap_err().to_string();
    assert!(e.contains("sums:"), "{e}");
}

/// The question asked of the test rows in two partitions (`question_counts`), the counts and
/// log-likelihoods added, is Table I of the run's evaluation.
#[test]
fn the_question_asked_of_partitions_adds_up_to_table_one() {
    use latentbn::pipeline::partition::question_counts;
    let dir = scratch("question-counts");
    let (data, model, e) = small_run(&dir);
    let c = e.classification.as_ref().unwrap();
    let test = &data.manifest.split.test;
    let (a, b) = test.split_at(test.len() / 2);
    let parts = [a, b].map(|p| question_counts(&model, &data, p).unwrap().unwrap());
    assert_eq!(parts[0].classes, c.classes);
    let k = c.classes.len();
    let summed: Vec<Vec<usize>> = (0..k)
        .map(|t| {
            (0..k)
                .map(|p| (parts[0].counts[t][p] + parts[1].counts[t][p]) as usize)
                .collect()
        })
        .collect();
    assert_eq!(summed, c.network.counts);
    let ll = (parts[0].log_likelihood + parts[1].log_likelihood) / c.test_rows as f64;
    let want = c.network.mean_log_likelihood.unwrap();
    assert!(
        (ll - want).abs() <= 1e-12 * want.abs(),
        "{ll} against {want}"
    );
}

/// The run's network learned again from its training rows' states is the run's own, and
/// from those rows merged into distinct configurations with counts — split in two partitions
/// whose tables are summed — the same again: what the reduce of a run past one machine learns.
#[test]
fn a_network_learned_again_from_merged_counts_is_the_runs() {
    use latentbn::bn::DiscreteData;
    use latentbn::pipeline::config::EvidenceMode;
    use latentbn::pipeline::discrete::discretise;
    use latentbn::pipeline::relearn_network;
    use std::collections::BTreeMap;
    let dir = scratch("relearn");
    let (data, model, _) = small_run(&dir);
    let states = discretise(&data, &data.train_rows(), &model.models, EvidenceMode::Hard);
    assert!(
        states.soft.iter().all(Option::is_none),
        "the small world has no blanks"
    );
    let again = relearn_network(&model, &states).unwrap();
    assert_eq!(again.network.parents, model.network.parents);
    assert_eq!(again.network.cpts, model.network.cpts);
    // Two partitions, each its distinct rows with counts; the tables summed.
    let n = states.n_rows();
    let mut table: BTreeMap<Vec<u32>, f64> = BTreeMap::new();
    for part in [0..n / 3, n / 3..n] {
        let mut own: BTreeMap<Vec<u32>, f64> = BTreeMap::new();
        for r in part {
            let row: Vec<u32> = states.columns.iter().map(|c| c[r]).collect();
            *own.entry(row).or_default() += 1.0;
        }
        for (row, c) in own {
            *table.entry(row).or_default() += c;
        }
    }
    assert!(table.len() < n, "{} distinct of {n}", table.len());
    let merged = DiscreteData {
        vars: states.vars.clone(),
        columns: (0..states.vars.len())
            .map(|v| table.keys().map(|row| row[v]).collect())
            .collect(),
        weights: Some(table.values().copied().collect()),
        soft: vec![None; states.vars.len()],
    };
    let from_counts = relearn_network(&model, &merged).unwrap();
    assert_eq!(from_counts.network.parents, model.network.parents);
    assert_eq!(from_counts.network.cpts, model.network.cpts);
    assert_eq!(from_counts.train_rows, n);
    // Other variables are refused.
    let mut other = states.clone();
    other.vars[0].name.push('x');
    assert!(relearn_network(&model, &other).is_err());
}
