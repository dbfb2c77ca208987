//! `latentbn gplvm …`: fit a model to a CSV, evaluate the bound, discretise.

use super::{Progress, print_json};
use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use latentbn::gplvm::model::TrainOptions;
use latentbn::gplvm::{GplvmModel, Observations, Params, SeparationPrior, bound};
use latentbn::table::read_numeric;
use serde_json::json;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub enum GplvmCommand {
    /// Fit a Bayesian GP-LVM to the numeric columns of a CSV and write the model file.
    Fit(FitArgs),
    /// Evaluate the bound L at given parameters on the CSV values exactly as given.
    Bound(BoundArgs),
    /// Hard and soft states (inducing points) of the training rows, or of new rows.
    Assign(AssignArgs),
}

#[derive(Args, Debug)]
pub struct FitArgs {
    /// Data: CSV with a header, or whitespace-separated columns; finite numbers.
    #[arg(long, value_name = "DATA.csv")]
    csv: PathBuf,
    /// Latent dimension Q.
    #[arg(long, value_name = "Q", default_value_t = 2)]
    latent: usize,
    /// Number of inducing points M (the stream's discrete states).
    #[arg(long, value_name = "M", default_value_t = 20)]
    inducing: usize,
    /// Maximum number of L-BFGS iterations.
    #[arg(long, value_name = "N", default_value_t = 1000)]
    iters: usize,
    /// Seed of the initialisation (S and Z): the same seed, the same fit.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Strength β_U of the inducing-point separation prior (paper eq. 6).
    #[arg(long, value_name = "B", default_value_t = SeparationPrior::default().beta)]
    prior_beta: f64,
    /// Width θ_U of the prior's RBF, in lengthscales of the GP's kernel.
    #[arg(long, value_name = "W", default_value_t = SeparationPrior::default().width)]
    prior_width: f64,
    /// Fit without the separation prior (the standard Bayesian GP-LVM).
    #[arg(long)]
    no_prior: bool,
    /// Fit the values as given (no standardising to mean 0, sd 1).
    #[arg(long)]
    no_standardise: bool,
    /// Fit on N rows drawn at random (by the seed) and place the others as new points with the
    /// model fixed; default: fit every row.
    #[arg(long, value_name = "N")]
    fit_rows: Option<usize>,
    /// Where to write the model (JSON).
    #[arg(long, value_name = "MODEL.json")]
    out: PathBuf,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    rerun: super::RerunArgs,
}

#[derive(Args, Debug)]
pub struct BoundArgs {
    /// Data as for `fit`, used as given (no standardising).
    #[arg(long, value_name = "DATA.csv")]
    csv: PathBuf,
    /// JSON: x_mean, x_var (N×Q), z (M×Q), kernel_variance, lengthscales,
    /// noise_variance; or a model file.
    #[arg(long, value_name = "PARAMS.json")]
    params: PathBuf,
    /// Print `{"elbo", "likelihood", "kl"}`.
    #[arg(long)]
    json: bool,
    /// GPy's jitter on Kmm (1e-8) instead of the model's (1e-8 + 1e-6 σ_f²): GPy's bound.
    #[arg(long)]
    gpy_jitter: bool,
}

#[derive(Args, Debug)]
pub struct AssignArgs {
    /// A model file written by `fit`.
    #[arg(long, value_name = "MODEL.json")]
    model: PathBuf,
    /// New rows (raw, the training columns) to discretise; default: the training rows.
    #[arg(long, value_name = "NEW.csv")]
    csv: Option<PathBuf>,
    /// Print one JSON object with hard and soft states.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: GplvmCommand) -> anyhow::Result<()> {
    match cmd {
        GplvmCommand::Fit(a) => fit(a),
        GplvmCommand::Bound(a) => eval_bound(a),
        GplvmCommand::Assign(a) => assign(a),
    }
}

fn fit(a: FitArgs) -> anyhow::Result<()> {
    let logger = a.rerun.open()?;
    for (flag, v) in [
        ("--prior-beta", a.prior_beta),
        ("--prior-width", a.prior_width),
    ] {
        if !v.is_finite() || v < 0.0 || (flag == "--prior-width" && v == 0.0) {
            bail!("{flag} {v}: must be a finite number (> 0 for the width, ≥ 0 for the strength)");
        }
    }
    let table = read_numeric(&a.csv)?;
    let opts = TrainOptions {
        latent_dim: a.latent,
        inducing: a.inducing,
        max_iters: a.iters,
        seed: a.seed,
        prior: (!a.no_prior).then_some(SeparationPrior {
            beta: a.prior_beta,
            width: a.prior_width,
        }),
        standardise: !a.no_standardise,
        fit_rows: a.fit_rows,
    };
    let (n, d) = (table.values.nrows(), table.values.ncols());
    let bar = Progress::new("GP-LVM", a.iters as u64, a.json);
    let start = Instant::now();
    let model = GplvmModel::train(table.columns, table.values.as_ref(), &opts, |p| {
        bar.set_position(p.iter as u64);
        bar.message(format!("bound {:.3}", p.elbo));
        ControlFlow::Continue(())
    })
    .with_context(|| format!("{}", a.csv.display()))?;
    let seconds = start.elapsed().as_secs_f64();
    bar.finish();
    model
        .save(&a.out)
        .with_context(|| format!("{}: cannot write the model", a.out.display()))?;
    #[cfg(feature = "rerun")]
    if let Some(log) = &logger {
        log.bound("fit", &model.trace_per_row())?;
        let view = latentbn::figures::latent::LatentView::new(&model, "fit", 100)
            .map_err(anyhow::Error::msg)?;
        log.latent("fit", &view)?;
        log.flush()?;
    }
    #[cfg(not(feature = "rerun"))]
    let _ = logger;
    let states_used = model.assign_training().states_used();
    let f = &model.fit;
    if a.json {
        print_json(&json!({
            "elbo": f.elbo, "log_prior": f.log_prior, "n": n, "d": d, "q": a.latent,
            "m": a.inducing, "iters": f.iters, "seconds": seconds, "states_used": states_used,
            "min_separation": model.min_separation(), "stop": f.stop,
            "fitted_rows": model.fitted_rows(),
        }));
    } else {
        println!(
            "fitted {n}×{d} data with Q = {}, M = {} in {} iterations ({:?}), {seconds:.2} s",
            a.latent, a.inducing, f.iters, f.stop
        );
        if let Some(rows) = f.fitted_rows {
            println!(
                "(the bound over {rows} rows drawn at random; the others placed as new points)"
            );
        }
        println!("bound L = {:.6}, log p(U) = {:.6}", f.elbo, f.log_prior);
        println!(
            "states used: {states_used} of {}; closest inducing points {:.3} lengthscales apart",
            a.inducing,
            model.min_separation()
        );
        println!("wrote {}", a.out.display());
    }
    Ok(())
}

fn eval_bound(a: BoundArgs) -> anyhow::Result<()> {
    let table = read_numeric(&a.csv)?;
    let file = a.params.display().to_string();
    let text =
        std::fs::read_to_string(&a.params).with_context(|| format!("{file}: cannot read"))?;
    let params: Params =
        serde_json::from_str(&text).with_context(|| format!("{file}: not a parameter file"))?;
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("{file}: {e}"))?;
    if params.n() != table.values.nrows() {
        bail!(
            "{file}: x_mean has {} rows but {} has {} data rows",
            params.n(),
            a.csv.display(),
            table.values.nrows()
        );
    }
    let obs = Observations::new(table.values);
    let obs = if a.gpy_jitter {
        obs.with_gpy_jitter()
    } else {
        obs
    };
    let b = bound(&obs, &params).with_context(|| file.clone())?;
    if a.json {
        print_json(&json!({"elbo": b.elbo(), "likelihood": b.likelihood, "kl": b.kl}));
    } else {
        println!(
            "bound L = {:.10} (likelihood {:.10}, KL {:.10})",
            b.elbo(),
            b.likelihood,
            b.kl
        );
    }
    Ok(())
}

fn assign(a: AssignArgs) -> anyhow::Result<()> {
    let model = GplvmModel::load(&a.model)?;
    let states = match &a.csv {
        None => model.assign_training(),
        Some(path) => {
            let table = read_numeric(path)?;
            if table.values.ncols() != model.columns.len() {
                bail!(
                    "{}: {} columns, but the model was fitted to {}",
                    path.display(),
                    table.values.ncols(),
                    model.columns.len()
                );
            }
            model
                .assign_new(table.values.as_ref())
                .with_context(|| a.model.display().to_string())?
        }
    };
    let m = model.params.m();
    if a.json {
        let soft: Vec<Vec<f64>> = (0..states.soft.nrows())
            .map(|i| states.soft.row(i).iter().copied().collect())
            .collect();
        print_json(&json!({
            "m": m, "hard": states.hard, "soft": soft, "states_used": states.states_used(),
            "min_separation": model.min_separation(), "mean_separation": model.mean_separation(),
        }));
    } else {
        println!("row,state,probability");
        for (i, &k) in states.hard.iter().enumerate() {
            println!("{i},{k},{:.6}", states.soft[(i, k)]);
        }
        eprintln!(
            "{} of {m} states used; closest inducing points {:.3} lengthscales apart",
            states.states_used(),
            model.min_separation()
        );
    }
    Ok(())
}
