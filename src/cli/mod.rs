//! Command-line definitions (clap) and dispatch. Every failure is reported by `main` as one line
//! on stderr with exit code 2.

mod app;
mod bn;
mod gplvm;
mod grasp;
mod render;
mod run;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Bayesian networks over high-dimensional observation streams, discretised by sparse
/// variational GP-LVMs.
#[derive(Parser, Debug)]
#[command(name = "latentbn", version, about, long_about = None)]
pub struct Cli {
    /// Without a command: the interactive explorer (`app`).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Bayesian GP-LVM with the inducing-point separation prior: fit, evaluate, discretise.
    Gplvm {
        #[command(subcommand)]
        command: gplvm::GplvmCommand,
    },
    /// The interactive explorer (a window): trains the built-in grasp world in the background
    /// (the default when no command is given).
    App(app::AppArgs),
    /// The whole method on a dataset (the built-in grasp world by default): GP-LVM states,
    /// network, evaluation; writes the model and the report.
    Run(run::RunArgs),
    /// Ask a trained run: the posterior of a stream given evidence, decoded samples.
    Infer(run::InferArgs),
    /// One figure of a trained run as PNG (headless; a software adapter suffices).
    Render(render::RenderArgs),
    /// The synthetic grasp world: the built-in stream data.
    Grasp {
        #[command(subcommand)]
        command: grasp::GraspCommand,
    },
    /// Discrete Bayesian networks: score, learn (structure and parameters), query, compare.
    Bn {
        #[command(subcommand)]
        command: bn::BnCommand,
    },
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let Some(command) = cli.command else {
        return app::run(app::AppArgs::default());
    };
    match command {
        Command::Gplvm { command } => gplvm::run(command),
        Command::Bn { command } => bn::run(command),
        Command::Grasp { command } => grasp::run(command),
        Command::App(a) => app::run(a),
        Command::Run(a) => run::run(a),
        Command::Render(a) => render::run(a),
        Command::Infer(a) => run::infer(a),
    }
}

/// `--rerun save FILE.rrd | spawn | connect [ADDR]`: log the results to the rerun viewer.
#[derive(clap::Args, Debug, Default)]
pub struct RerunArgs {
    /// Log to rerun: `save FILE.rrd`, `spawn` (start a viewer) or `connect [ADDR]`.
    #[arg(long, num_args = 1..=2, value_names = ["MODE", "ARG"])]
    rerun: Option<Vec<String>>,
}

#[cfg(feature = "rerun")]
pub type Logger = latentbn::rerun_log::Logger;

/// Without the `rerun` feature there is nothing to log to.
#[cfg(not(feature = "rerun"))]
pub enum Logger {}

impl RerunArgs {
    /// Opens the recording when asked for; the flag is checked before any work starts.
    pub fn open(&self) -> anyhow::Result<Option<Logger>> {
        let Some(words) = &self.rerun else {
            return Ok(None);
        };
        #[cfg(feature = "rerun")]
        {
            let sink = latentbn::rerun_log::Sink::parse(words).map_err(anyhow::Error::msg)?;
            Ok(Some(Logger::open(&sink)?))
        }
        #[cfg(not(feature = "rerun"))]
        {
            anyhow::bail!(
                "--rerun {}: this build has no rerun support (built without the 'rerun' feature)",
                words.join(" ")
            )
        }
    }
}

/// A progress bar on stderr, shown only when stdout is a terminal and `--json` was not given.
pub fn progress_bar(len: u64, json: bool) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if json || !std::io::stdout().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// Prints a JSON value on one line of stdout.
pub fn print_json(v: &serde_json::Value) {
    println!("{v}");
}
