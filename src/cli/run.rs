//! `latentbn run` (the whole method on a dataset, the built-in grasp world by default) and
//! `latentbn infer` (questions to a trained run).

use super::{Progress, print_json};
use anyhow::Context;
use clap::Args;
use latentbn::bn::query::{likelihoods, parse_hard, parse_values};
use latentbn::dataset::Dataset;
use latentbn::grasp::{WorldConfig, generate};
use latentbn::pipeline::{Event, PipelineConfig, PipelineModel, evaluate, train};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde_json::json;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// A dataset (streams.json + CSV); default: the grasp world, into RUNDIR/data.
    #[arg(long, value_name = "DIR")]
    data: Option<PathBuf>,
    /// Output: model.json, report.md/.json, evaluation.json, states.csv, network.bif/.graphml, run.json, figures/.
    #[arg(long, value_name = "RUNDIR")]
    out: PathBuf,
    /// Run configuration (TOML, every key optional; docs/cli.md, *Configuration*); with --preset, its keys
    /// override the preset's.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// paper: the paper's method (ψ1 states, M = 10, hard evidence, BIC).
    #[arg(long, value_enum)]
    preset: Option<Preset>,
    /// Do not write the figures (RUNDIR/figures/*.png).
    #[arg(long)]
    no_figures: bool,
    /// Skip the comparisons: Fig. 1's fits without the prior (gplvm.compare_without_prior =
    /// false, half the training) and the other discretisers' searches (evaluate.discretisers =
    /// false).
    #[arg(long)]
    no_comparison: bool,
    #[command(flatten)]
    rerun: super::RerunArgs,
    /// Print the report as one JSON object instead of a summary, and progress as JSON lines
    /// on stderr.
    #[arg(long)]
    json: bool,
}

/// The named configurations of `--preset`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Preset {
    Default,
    Paper,
}

#[derive(Args, Debug)]
pub struct InferArgs {
    /// A run directory written by `latentbn run` (or its model.json).
    #[arg(long, value_name = "RUNDIR")]
    model: PathBuf,
    /// STREAM=STATE,… ; a continuous stream also as a vector: upos=0.3:0.0:0.9 (object heights),
    /// NA for a coordinate not observed (upos=0.3:NA:0.9).
    #[arg(long, value_name = "SPEC", default_value = "")]
    evidence: String,
    /// Soft evidence, a likelihood per state of the stream (its states in the network, as
    /// `--target` lists them): "obcl=0:0:0.2:0.8:0:0,dir=…".
    #[arg(long, value_name = "STREAM=l1:l2…", default_value = "")]
    soft: String,
    /// The stream asked about.
    #[arg(long, value_name = "STREAM")]
    target: String,
    /// Decoded samples of a continuous target (eq. 9, through the GP).
    #[arg(long, value_name = "K", default_value_t = 10)]
    samples: usize,
    /// Print log p(y | evidence) at this observation of the target (Monte Carlo).
    #[arg(long, value_name = "V1:V2:…")]
    at: Option<String>,
    /// Latent samples of the density estimate.
    #[arg(long, value_name = "K", default_value_t = 1000)]
    density_samples: usize,
    /// Seed of the samples.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let mut config = match (&a.config, a.preset) {
        (Some(p), Some(Preset::Paper)) => PipelineConfig::load_over(p, &PipelineConfig::paper())?,
        (Some(p), _) => PipelineConfig::load(p)?,
        (None, Some(Preset::Paper)) => PipelineConfig::paper(),
        (None, _) => PipelineConfig::default(),
    };
    if a.no_comparison {
        config.gplvm.compare_without_prior = false;
        config.evaluate.discretisers = false;
    }
    let mut seconds = Vec::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, seconds: &mut Vec<(String, f64)>| {
        seconds.push((name.to_string(), clock.elapsed().as_secs_f64()));
        clock = Instant::now();
    };
    let logger = a.rerun.open()?;
    // The figures' graphics adapter is found before any training (a second at most), so a
    // machine without one says so at once; the text results never need it.
    let mut headless = if a.no_figures {
        None
    } else {
        Some(latentbn::figures::headless::Headless::new().map_err(|e| {
            anyhow::anyhow!("{e}; or pass --no-figures (the reports need no graphics)")
        })?)
    };
    // A user's data is checked before anything is written.
    let given = a.data.as_deref().map(Dataset::load).transpose()?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let (data, data_dir) = match given {
        Some(d) => (d, a.data.clone().expect("given")),
        None => {
            let dir = a.out.join("data");
            let bar = Progress::new("grasp world", 48, a.json);
            generate(&WorldConfig::default(), &|done, _| {
                bar.set_position(done as u64)
            })?
            .save(&dir)?;
            bar.finish();
            lap("generate", &mut seconds);
            (Dataset::load(&dir)?, dir)
        }
    };
    if data.index_column {
        eprintln!(
            "note: {}: its first column has no name (pandas' index): read as row labels, left out",
            data_dir.join(&data.manifest.csv).display()
        );
    }
    latentbn::pipeline::RunDir::record_data(&a.out, &data_dir, &data.manifest.split)
        .with_context(|| format!("{}: cannot write", a.out.join("run.json").display()))?;
    let continuous = data
        .manifest
        .streams
        .iter()
        .filter(|s| s.kind == latentbn::dataset::StreamKind::Continuous)
        .count();
    let bar = Progress::new("streams", continuous as u64, a.json);
    // When each of training's stages began, for the breakdown of its time.
    let stages = std::sync::Mutex::new(Vec::<(String, Instant)>::new());
    let model = train(&data, &config, &|e| {
        match e {
            Event::Stage(name) => {
                bar.stage(name);
                let mut stages = stages.lock().expect("not poisoned");
                stages.push((name.to_string(), Instant::now()));
            }
            Event::StreamDone { stream, done, .. } => {
                bar.set_position(done as u64);
                bar.message(format!("{stream} done"));
            }
            Event::Iteration {
                stream, iter, elbo, ..
            } if iter % 50 == 0 => {
                bar.message(format!("{stream}: iteration {iter}, bound {elbo:.1}"));
            }
            Event::Iteration { .. } | Event::Candidate { .. } => {}
        }
        ControlFlow::Continue(())
    })?;
    bar.finish();
    let trained = Instant::now();
    lap("train", &mut seconds);
    let model_path = a.out.join("model.json");
    model
        .save(&model_path)
        .with_context(|| format!("{}: cannot write", model_path.display()))?;
    let bar = Progress::new("evaluate", 1, a.json);
    let evaluation = evaluate(&model, &data)?;
    bar.finish();
    lap("evaluate", &mut seconds);
    let write = |name: &str, bytes: &[u8]| -> anyhow::Result<()> {
        let p = a.out.join(name);
        latentbn::fsutil::write_atomic(&p, bytes)
            .with_context(|| format!("{}: cannot write", p.display()))
    };
    // The reports are written before the figures and the rerun log, and again with their
    // times after them: a figure or a logging sink that fails loses nothing else.
    let stages = stages.into_inner().expect("not poisoned");
    let reports = |seconds: &[(String, f64)]| -> anyhow::Result<serde_json::Value> {
        let mut seconds = seconds.to_vec();
        let total: f64 = seconds.iter().map(|s| s.1).sum();
        seconds.push(("total".into(), total));
        // Training's stages, after the total they are part of.
        for (i, (name, began)) in stages.iter().enumerate() {
            let ended = stages.get(i + 1).map_or(trained, |s| s.1);
            seconds.push((format!("train_{name}"), (ended - *began).as_secs_f64()));
        }
        latentbn::pipeline::RunDir::write_reports(&a.out, &evaluation, &seconds)
            .with_context(|| format!("{}: cannot write the reports", a.out.display()))
    };
    write("evaluation.json", &serde_json::to_vec(&evaluation)?)?;
    latentbn::pipeline::RunDir::write_states(&a.out, &model, &data)
        .with_context(|| format!("{}: cannot write", a.out.join("states.csv").display()))?;
    latentbn::pipeline::RunDir::write_network(&a.out, &model)
        .with_context(|| format!("{}: cannot write the network", a.out.display()))?;
    let mut report = reports(&seconds)?;
    let run = latentbn::figures::Run {
        model: &model,
        evaluation: &evaluation,
        data: Some((&data, data_dir.as_path())),
    };
    if let Some(h) = headless.as_mut() {
        latentbn::figures::export_all(h, &run, &a.out.join("figures")).with_context(|| {
            format!(
                "figures (the model and the reports are written in {})",
                a.out.display()
            )
        })?;
        lap("figures", &mut seconds);
        report = reports(&seconds)?;
    }
    #[cfg(feature = "rerun")]
    if let Some(log) = &logger {
        // A viewer that is away is a warning, not a lost run.
        match log.run(&run).and_then(|()| log.flush()) {
            Ok(()) => {
                lap("rerun", &mut seconds);
                report = reports(&seconds)?;
            }
            Err(e) => eprintln!("warning: {e:#}; the run's files are written"),
        }
    }
    #[cfg(not(feature = "rerun"))]
    let _ = logger;
    let total = report["seconds"]["total"].as_f64().unwrap_or_default();
    if a.json {
        print_json(&report);
    } else {
        println!(
            "trained on {} rows of {} -> {}",
            model.train_rows,
            data_dir.display(),
            a.out.display()
        );
        if let Some(c) = &evaluation.classification {
            let acc: Vec<String> = c
                .classes
                .iter()
                .zip(&c.network.accuracy_per_class)
                .zip(&c.baseline.accuracy_per_class)
                .map(|((t, n), b)| format!("{t} {:.0} % (baseline {:.0} %)", 100.0 * n, 100.0 * b))
                .collect();
            println!("{} accuracy: {}", c.target, acc.join(", "));
        }
        if let Some(shd) = evaluation.structure.shd {
            println!(
                "{} edges learned, SHD to the true structure {shd}",
                evaluation.structure.edges.len()
            );
        }
        println!(
            "{total:.1} s; report: {}",
            a.out.join("report.md").display()
        );
    }
    Ok(())
}

pub(super) fn model_path(p: &Path) -> PathBuf {
    if p.is_dir() {
        p.join("model.json")
    } else {
        p.to_path_buf()
    }
}

pub fn infer(a: InferArgs) -> anyhow::Result<()> {
    let model = PipelineModel::load(&model_path(&a.model))?;
    let mut evidence = model.evidence(&parse_hard(&a.evidence)?)?;
    for (name, values) in parse_values(&a.soft)? {
        let (v, e) = likelihoods(&model.network, &name, &values, true)?;
        if evidence.iter().any(|(s, _)| *s == v) {
            anyhow::bail!("--soft: '{name}' is observed by --evidence too");
        }
        evidence.push((v, e));
    }
    let target = model.stream(&a.target)?;
    if evidence.iter().any(|(s, _)| *s == target) {
        anyhow::bail!("'{}' is both the target and observed", a.target);
    }
    let p = model.posterior(&evidence, target)?;
    let states = &model.network.vars[target].states;
    let mut out = json!({
        "target": a.target,
        "posterior": states.iter().cloned().zip(p.iter().map(|&x| json!(x))).collect::<serde_json::Map<_, _>>(),
    });
    if model.is_continuous(target) && a.samples > 0 {
        let d = model.decode(target, &p, a.samples, &mut StdRng::seed_from_u64(a.seed))?;
        let rows = |m: &faer::Mat<f64>| -> Vec<Vec<f64>> {
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
                .collect()
        };
        out["columns"] = json!(model.streams[target].columns);
        out["samples"] = json!(rows(&d.mean));
        out["variance"] = json!(rows(&d.variance));
        out["latent"] = json!(rows(&d.latent));
    }
    if let Some(spec) = &a.at {
        let y: Vec<f64> = spec
            .split(':')
            .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<_>>()
            .with_context(|| {
                format!("--at '{spec}' is not a list of finite numbers separated by ':'")
            })?;
        if !model.is_continuous(target) {
            anyhow::bail!("--at needs a continuous target; '{}' is discrete", a.target);
        }
        let mut rng = StdRng::seed_from_u64(a.seed ^ 0x5eed);
        out["log_density"] =
            json!(model.log_density(target, &p, &y, a.density_samples.max(1), &mut rng)?);
    }
    if a.json {
        print_json(&out);
    } else {
        if let Some(ld) = out.get("log_density") {
            println!(
                "log p({} = {} | evidence) = {ld}",
                a.target,
                a.at.as_deref().unwrap_or_default()
            );
        }
        println!("p({} | evidence):", a.target);
        for (s, x) in states.iter().zip(&p) {
            println!("  {s:>14} {x:.4}");
        }
        if let Some(samples) = out.get("samples").and_then(|v| v.as_array()) {
            println!(
                "decoded samples ({}), mean ± sd:",
                model.streams[target].columns.join(", ")
            );
            for (m, v) in samples
                .iter()
                .zip(out["variance"].as_array().expect("variance"))
            {
                let cells: Vec<String> = m
                    .as_array()
                    .expect("row")
                    .iter()
                    .zip(v.as_array().expect("row"))
                    .map(|(m, v)| {
                        format!(
                            "{:.4} ± {:.4}",
                            m.as_f64().unwrap_or(f64::NAN),
                            v.as_f64().unwrap_or(f64::NAN).sqrt()
                        )
                    })
                    .collect();
                println!("  {}", cells.join(", "));
            }
        }
    }
    Ok(())
}
