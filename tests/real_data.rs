//! Small samples of two real data sets (tests/fixtures/real/, made by bench/real/make_real.py):
//! 300 cells of the Sachs flow cytometry with its consensus network, and 300 digits of the UCI
//! multiple-features set in two views with its own question in streams.json. The pipeline
//! runs on each as a user's data, and the discretisers' table agrees with the evaluation's
//! own numbers where they measure the same thing.

use crate::common::{fixture, scratch_dir};
use latentbn::dataset::Dataset;
use latentbn::pipeline::config::{Latent, OneColumn};
use latentbn::pipeline::{PipelineConfig, evaluate, train};
use std::ops::ControlFlow;

/// Short fits: the test is of the plumbing and the agreement, not of the numbers' quality.
const QUICK: &str = "[gplvm]\ninducing = 6\nwide_columns = 32\nwide_inducing = 8\niters = 60\ncompare_without_prior = false\n[states]\ncandidates = [2, 3, 4]\ncount = 3\n[evaluate]\nsamples = 20\nsphere_points = 16\n";

fn quick() -> PipelineConfig {
    let dir = scratch_dir("real-config");
    let path = dir.join("quick.toml");
    std::fs::write(&path, QUICK).unwrap();
    PipelineConfig::load(&path).unwrap()
}

#[test]
fn sachs_sample_beside_the_naive_discretisers() {
    let data = Dataset::load(&fixture("real/sachs")).unwrap();
    assert_eq!((data.rows, data.manifest.structure.len()), (300, 17));
    // With the bootstrap's skeleton (`bn.bootstrap`), for the model and every discretiser.
    let mut config = quick();
    config.bn.bootstrap = 4;
    let model = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap();
    assert!(
        model.search.contains("of 4 bootstrap resamples"),
        "{}",
        model.search
    );
    let e = evaluate(&model, &data).unwrap();
    assert!(e.classification.is_none(), "the data asks no question");
    let names: Vec<&str> = e.discretisers.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "the model's (GP-LVM states)",
            "the paper's (ψ1, one state per inducing point)",
            "equal-frequency bins",
            "k-means",
            "k-means on the latent means"
        ]
    );
    let ours = &e.discretisers[0];
    assert_eq!(ours.shd, e.structure.shd);
    assert_eq!(ours.edges, e.structure.edges.len());
    for d in &e.discretisers {
        assert_eq!(d.states.len(), 11, "{}", d.name);
        let (p, r, f) = (
            d.skeleton_precision.unwrap(),
            d.skeleton_recall.unwrap(),
            d.skeleton_f1.unwrap(),
        );
        assert!((0.0..=1.0).contains(&p) && (0.0..=1.0).contains(&r));
        assert!(f <= p.max(r) + 1e-12 && f >= p.min(r) - 1e-12, "{}", d.name);
        assert!(d.test_density.is_finite(), "{}", d.name);
        assert!(d.accuracy.is_none());
    }
    // Every stream has one column, so every rule has M = 6 states a stream: the paper's one
    // per inducing point, the model's and the naive ones' by `states.one_column`.
    for d in &e.discretisers {
        assert!(d.states.iter().all(|(_, k)| *k == 6), "{d:?}");
    }
}

/// `states.one_column = "inducing"`: every Sachs protein (one column) has the paper's states,
/// one per inducing point by ψ1, and the report's ψ1 row is then the model's own network.
#[test]
fn one_column_streams_can_have_the_papers_states() {
    use latentbn::pipeline::config::OneColumn;
    let data = Dataset::load(&fixture("real/sachs")).unwrap();
    let mut config = quick();
    config.states.one_column = OneColumn::Inducing;
    let model = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap();
    for m in model.models.iter().flatten() {
        assert_eq!((m.rule_name(), m.k()), ("inducing", 6));
        assert!(m.states.is_none() && m.naive.is_none());
    }
    let e = evaluate(&model, &data).unwrap();
    let (ours, paper) = (&e.discretisers[0], &e.discretisers[1]);
    assert!(paper.name.starts_with("the paper's"));
    assert_eq!(
        (&ours.states, ours.edges, ours.shd, ours.test_density),
        (&paper.states, paper.edges, paper.shd, paper.test_density)
    );
}

/// A stream's M bounds every discretiser's K, not only the model's: with the only candidate
/// above M = 6, each rule falls back to `states.count` as the model does.
#[test]
fn no_discretiser_has_more_states_than_inducing_points() {
    let data = Dataset::load(&fixture("real/sachs")).unwrap();
    let mut config = quick();
    config.states.candidates = vec![8];
    // (Sachs' streams have one column: let K be chosen, as for a wider stream.)
    config.states.one_column = OneColumn::Chosen;
    let model = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap();
    let e = evaluate(&model, &data).unwrap();
    for d in e
        .discretisers
        .iter()
        .filter(|d| !d.name.starts_with("the paper"))
    {
        assert!(d.states.iter().all(|(_, k)| *k == 3), "{d:?}");
    }
}

#[test]
fn digits_sample_answers_its_own_question() {
    let data = Dataset::load(&fixture("real/mfeat")).unwrap();
    let q = data.manifest.question.as_ref().unwrap();
    assert_eq!(
        (q.target.as_str(), q.evidence_groups.as_slice()),
        ("digit", &["V".to_string()][..])
    );
    let mut config = quick();
    config.gplvm.latent = Latent::Auto;
    let model = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap();
    assert_eq!(model.config.evaluate.target.as_deref(), Some("digit"));
    // Q by ARD (`latent = "auto"`): each view of more than two columns is explored at
    // Q = min(D, 4) and fitted at the dimensions kept, at least two; the relevances are
    // relative to the largest, most relevant first.
    for name in ["pix", "mor"] {
        let m = model.models[model.stream(name).unwrap()].as_ref().unwrap();
        let c = m.latent_choice.as_ref().expect("Q chosen by ARD");
        assert_eq!((c.explored, c.relevance.len()), (4, 4), "{name}");
        assert_eq!(c.relevance[0], 1.0, "{name}");
        assert!(c.relevance.windows(2).all(|w| w[0] >= w[1]), "{name}");
        let kept = c.relevance.iter().filter(|&&r| r >= 0.05).count();
        assert_eq!(c.chosen, kept.max(2), "{name}");
        assert_eq!(m.gplvm.params.q(), c.chosen, "{name}");
        assert_eq!(c.rows, m.gplvm.params.n().min(1000), "{name}");
    }
    let e = evaluate(&model, &data).unwrap();
    let c = e
        .classification
        .as_ref()
        .expect("Table I for the data's question");
    assert_eq!(c.target, "digit");
    assert_eq!(c.evidence, ["pix", "mor"]);
    assert_eq!(c.classes.len(), 10);
    // The discretisers' first row is the model's network on the model's states: Table I's.
    let ours = &e.discretisers[0];
    assert_eq!(ours.accuracy, Some(c.network.accuracy));
    assert_eq!(ours.target_log_likelihood, c.network.mean_log_likelihood);
    for d in &e.discretisers {
        let a = d.accuracy.unwrap();
        assert!((0.0..=1.0).contains(&a) && d.target_log_likelihood.unwrap() < 0.0);
        assert!(d.shd.is_none());
    }
}

/// A configured target the data lack is refused before any fit, naming it; so is an evidence
/// group no stream is in.
#[test]
fn a_question_the_data_cannot_answer_is_refused() {
    let data = Dataset::load(&fixture("real/sachs")).unwrap();
    let mut config = quick();
    config.evaluate.target = Some("digit".into());
    let e = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap_err();
    assert_eq!(
        e.to_string(),
        "config: [evaluate] target 'digit' is not a discrete stream of the data"
    );
    config.evaluate.target = None;
    config.evaluate.evidence_groups = Some(vec!["P".into(), "Q".into()]);
    let e = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap_err();
    assert!(e.to_string().contains("evidence group 'Q'"), "{e}");
}

/// A wide view's fit_rows below its wide_inducing is refused before any fit, naming the
/// stream: the configuration's own check, at load, knows no stream's width.
#[test]
fn a_wide_streams_fit_rows_below_its_inducing_points_is_refused() {
    let data = Dataset::load(&fixture("real/mfeat")).unwrap();
    let mut config = quick();
    config.streams.insert(
        "pix".into(),
        latentbn::pipeline::config::StreamOverrides {
            fit_rows: Some(7),
            ..Default::default()
        },
    );
    config.validate().unwrap();
    let e = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap_err();
    assert!(
        e.to_string().starts_with(
            "config: stream 'pix' (240 columns) would fit 7 rows (fit_rows) for 8 inducing points"
        ),
        "{e}"
    );
}

/// The command line on a user's data: without a graphics adapter `run` says so before any
/// training (and `--no-figures` needs none); a rerun viewer that is away is one warning line,
/// and the run's files are all written.
#[test]
fn run_without_an_adapter_or_a_viewer() {
    use crate::common::{bin, refused, scratch};
    let dir = scratch("real-cli");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("quick.toml");
    std::fs::write(&config, QUICK).unwrap();
    let data = fixture("real/sachs");
    let out = dir.join("run");
    let started = std::time::Instant::now();
    let o = bin()
        .args(["run", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    let err = refused(&o, "no graphics adapter");
    assert!(err.contains("--no-figures"), "{err}");
    assert!(started.elapsed().as_secs_f64() < 5.0);
    assert!(!out.exists(), "nothing written before the check");
    let o = bin()
        .args(["run", "--no-figures", "--config"])
        .arg(&config)
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .args(["--rerun", "connect", "rerun+http://127.0.0.1:9/proxy"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    if cfg!(feature = "rerun") {
        assert_eq!(o.status.code(), Some(0), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(
            err.starts_with("warning: ") && err.contains("files are written"),
            "{err}"
        );
    }
    for f in [
        "model.json",
        "report.md",
        "report.json",
        "evaluation.json",
        "states.csv",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

/// Issue 28's missing cells on the digits sample: 2 % of the cells blank or `NA` (continuous
/// and the discrete target), the `mor` view missing altogether on a few rows and the digit on
/// a few test rows, written as a user's CSV and read back. The run keeps every row, the report
/// counts the gaps, rows without the target are not judged, and the network still classifies.
#[test]
fn missing_cells_keep_every_row() {
    use crate::common::scratch;
    use latentbn::dataset::{MISSING, StreamValues};
    use rand::{Rng, SeedableRng};
    let full = Dataset::load(&fixture("real/mfeat")).unwrap();
    let mut data = full.clone();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    for v in &mut data.values {
        match v {
            StreamValues::Continuous(x) => x.iter_mut().for_each(|c| {
                if rng.random::<f64>() < 0.02 {
                    *c = f64::NAN
                }
            }),
            StreamValues::Discrete(x) => x.iter_mut().for_each(|c| {
                if rng.random::<f64>() < 0.02 {
                    *c = MISSING
                }
            }),
        }
    }
    let mor = data.stream("mor").unwrap();
    let d = data.manifest.streams[mor].columns.len();
    let train_rows = data.train_rows();
    if let StreamValues::Continuous(x) = &mut data.values[mor] {
        for &r in &train_rows[..4] {
            x[r * d..(r + 1) * d].fill(f64::NAN);
        }
    }
    let digit = data.stream("digit").unwrap();
    let test = data.manifest.split.test.clone();
    if let StreamValues::Discrete(x) = &mut data.values[digit] {
        test[..3].iter().for_each(|&r| x[r] = MISSING);
    }
    // Through the CSV: missing cells are written blank and read back as missing.
    let dir = scratch("real-missing");
    data.save(&dir).unwrap();
    let text = std::fs::read_to_string(dir.join(&data.manifest.csv)).unwrap();
    let mut csv = String::new();
    for (i, line) in text.lines().enumerate() {
        // Half the blanks as `NA`, the way R writes them.
        let cells: Vec<&str> = line.split(',').collect();
        let cells: Vec<&str> = (cells.iter().enumerate())
            .map(|(j, c)| {
                if c.is_empty() && (i + j) % 2 == 0 {
                    "NA"
                } else {
                    c
                }
            })
            .collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    std::fs::write(dir.join(&data.manifest.csv), csv).unwrap();
    let back = Dataset::load(&dir).unwrap();
    let missing: Vec<usize> = back.values.iter().map(|v| v.missing_cells()).collect();
    assert_eq!(
        missing,
        data.values
            .iter()
            .map(|v| v.missing_cells())
            .collect::<Vec<_>>()
    );
    assert!(missing.iter().sum::<usize>() > 0);

    let judged_test = (test.iter()).filter(|&&r| back.observed(digit, r)).count();
    let model = train(&back, &quick(), &|_| ControlFlow::Continue(())).unwrap();
    let e = evaluate(&model, &back).unwrap();
    // `pix` (240 columns) is a wide stream under the quick configuration, `mor` (6) is not.
    let pix = back.stream("pix").unwrap();
    let q_m = |s: usize| {
        let p = &model.models[s].as_ref().unwrap().gplvm.params;
        (p.q(), p.m())
    };
    assert_eq!((q_m(pix), q_m(mor)), ((4, 8), (2, 6)));
    for s in [pix, mor] {
        let m = model.models[s].as_ref().unwrap();
        assert_eq!(
            m.gplvm.params.n(),
            train_rows.len(),
            "every training row kept"
        );
        assert!(m.gplvm.params.x_mean.col(0).iter().all(|v| v.is_finite()));
    }
    let counted: Vec<(String, usize)> = e
        .missing
        .iter()
        .map(|m| (m.stream.clone(), m.cells))
        .collect();
    let expected: Vec<(String, usize)> = (back.manifest.streams.iter().zip(&missing))
        .filter(|(_, n)| **n > 0)
        .map(|(s, n)| (s.name.clone(), *n))
        .collect();
    assert_eq!(counted, expected);
    let mor_gaps = e.missing.iter().find(|m| m.stream == "mor").unwrap();
    assert!(mor_gaps.unobserved_rows >= 4);
    let c = e.classification.as_ref().unwrap();
    assert_eq!(c.test_rows, judged_test);
    // The discretisers are compared over the observed cells: every rule has a finite
    // density and an accuracy well above chance (equal-frequency bins of two views' first
    // principal components, at K ≤ 4, are the weakest), and the first row is Table I's
    // network on the same rows.
    assert_eq!(e.discretisers.len(), 5);
    assert_eq!(e.discretisers[0].accuracy, Some(c.network.accuracy));
    for d in &e.discretisers {
        assert!(
            d.test_density.is_finite() && d.accuracy.unwrap() > 0.3,
            "{d:?}"
        );
    }
    // Far above chance (10 %). The criterion, at most 3 points below the complete
    // data, is measured on the 2 000 digits (bench/real/missing.sh): on this 300-row sample
    // with 60-iteration fits one seed's accuracy moves by ±5 points.
    assert!(c.network.accuracy > 0.5, "{}", c.network.accuracy);
}

/// `states.rule = "kmeans"` and `"quantile"` (issue 28, item 1): the network's states of a
/// continuous stream are the naive rule's bins of its own columns, with K chosen by the same
/// machinery, and everything downstream works on them — the training rows' states are the
/// bins', a raw observation gets its bin back through `assign`, its virtual evidence is each
/// state's Gaussian likelihood, the latent mixture has one component per state at its rows'
/// share, answers decode through the GP, the model survives a save and a load, and the
/// discretisers' first row is the model's own network (Table I's) and equals the report's row
/// of the same rule. A few cells of `mor`
/// blanked under the quantile rule: every row is kept and binned by its observed columns.
#[test]
fn naive_rules_make_the_networks_states() {
    use latentbn::naive::{NaiveBins, StateGaussians};
    use latentbn::pipeline::PipelineModel;
    use latentbn::pipeline::config::StateRule;
    use latentbn::pipeline::discrete::rows_of;
    let full = Dataset::load(&fixture("real/mfeat")).unwrap();
    for rule in [StateRule::Kmeans, StateRule::Quantile] {
        let mut data = full.clone();
        let mor = data.stream("mor").unwrap();
        if rule == StateRule::Quantile
            && let latentbn::dataset::StreamValues::Continuous(x) = &mut data.values[mor]
        {
            [3, 40, 41, 100].iter().for_each(|&c| x[c] = f64::NAN);
        }
        let mut config = quick();
        config.states.rule = rule;
        // The report's naive rows ask the question with hard states; so does this run, to be
        // compared with its own rule's row.
        config.evaluate.evidence = latentbn::pipeline::config::QuestionEvidence::Hard;
        let model = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap();
        let rows = data.train_rows();
        let e = evaluate(&model, &data).unwrap();
        let c = e.classification.as_ref().expect("Table I");
        let ours = &e.discretisers[0];
        assert_eq!(ours.accuracy, Some(c.network.accuracy));
        // The report's row of the same rule is the run itself: the same states, K chosen by
        // the same machinery (the J score of the run's pipeline), the same search.
        let naive = rule.naive().unwrap();
        let same = (e.discretisers.iter().find(|d| d.name == naive.name())).unwrap();
        assert_eq!(
            (
                &same.states,
                same.edges,
                same.accuracy,
                same.target_log_likelihood
            ),
            (
                &ours.states,
                ours.edges,
                ours.accuracy,
                ours.target_log_likelihood
            ),
            "{rule:?}"
        );
        // Paired against itself, the same classifications: no evidence of a difference; every
        // other row gets a p-value, the model's own none.
        assert_eq!(ours.mcnemar_p, None);
        assert_eq!(same.mcnemar_p, Some(1.0), "{rule:?}");
        assert!(
            e.discretisers[1..]
                .iter()
                .all(|d| d.mcnemar_p.is_some_and(|p| p > 0.0 && p <= 1.0))
        );
        for s in (0..data.manifest.streams.len()).filter(|&s| model.is_continuous(s)) {
            let m = model.models[s].as_ref().unwrap();
            let name = &data.manifest.streams[s].name;
            let k = m.k();
            assert!(m.naive.is_some() && m.states.is_none(), "{name}");
            assert_eq!(m.rule_name(), format!("{rule:?}").to_lowercase());
            assert!(
                (2..=4).contains(&k) && m.curves().0.is_some(),
                "{name} K {k}"
            );
            assert!(ours.states.contains(&(name.clone(), k)));
            // The training rows' states are the rule's bins of the model-space rows.
            let y = m.gplvm.y.as_ref();
            let bins = NaiveBins::fit(rule.naive().unwrap(), y, k, config.seed + s as u64);
            let hard: Vec<usize> = bins.assign(y).iter().map(|&b| b as usize).collect();
            let trained = m.assign_training();
            assert_eq!(trained.hard, hard, "{name}");
            // A raw observation is binned the same way.
            let raw = rows_of(&data, s, &rows[..20]);
            assert_eq!(model.assign(s, raw.as_ref()).unwrap().hard, hard[..20]);
            // Virtual evidence: each state's Gaussian likelihood, up to the row's factor (a
            // state hundreds of nats below the row's own is 0).
            let g = StateGaussians::fit(y, &bins.assign(y), k);
            let lik = m.state_likelihoods(&trained);
            let log = g.log_likelihoods(y);
            for i in [0, 7, 19] {
                let h = hard[i];
                for t in 0..k {
                    let ours = (lik[(i, t)] / lik[(i, h)]).ln();
                    let direct = log[(i, t)] - log[(i, h)];
                    if direct > -100.0 {
                        let close = (ours - direct).abs() < 1e-6 * direct.abs().max(1.0);
                        assert!(close, "{name} row {i}: {ours} {direct}");
                    } else {
                        assert!(ours < -90.0, "{name} row {i}: {ours} {direct}");
                    }
                }
            }
            // One latent component per state, at its share of the training rows.
            assert_eq!(m.mixture.len(), k);
            for t in 0..k {
                let share = hard.iter().filter(|&&h| h == t).count() as f64 / hard.len() as f64;
                assert!(
                    (m.mixture.weights[t] - share).abs() < 1e-9,
                    "{name} state {t}"
                );
            }
            let mu: Vec<f64> = (0..k).map(|t| (t == 0) as u8 as f64).collect();
            let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(1);
            let d = model.decode(s, &mu, 5, &mut rng).unwrap();
            assert!(d.mean.col(0).iter().all(|v| v.is_finite()));
        }
        // The explorer's retrain of one stream with a K of its own: that stream gets it, the
        // other keeps its states.
        let mut edit = config.clone();
        edit.streams.entry("mor".into()).or_default().states = Some(2);
        let again = latentbn::pipeline::retrain_stream(
            &data,
            &edit,
            &model,
            "mor",
            latentbn::pipeline::Refit::Fresh,
            &|_| ControlFlow::Continue(()),
        )
        .unwrap();
        let (pix, mor) = (data.stream("pix").unwrap(), data.stream("mor").unwrap());
        let k = |m: &PipelineModel, s: usize| m.models[s].as_ref().unwrap().k();
        assert_eq!(k(&again, mor), 2);
        assert!(again.models[mor].as_ref().unwrap().naive.is_some());
        assert_eq!(
            again.models[pix].as_ref().unwrap().naive,
            model.models[pix].as_ref().unwrap().naive
        );
        let dir = scratch_dir("naive-rule");
        model.save(&dir.join("model.json")).unwrap();
        let back = PipelineModel::load(&dir.join("model.json")).unwrap();
        let s = back.stream("pix").unwrap();
        let raw = rows_of(&data, s, &rows[..30]);
        assert_eq!(
            back.assign(s, raw.as_ref()).unwrap().hard,
            model.assign(s, raw.as_ref()).unwrap().hard
        );
    }
}
