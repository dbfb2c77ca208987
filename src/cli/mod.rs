//! Command-line definitions (clap) and dispatch. Every failure is reported by `main` as one line
//! on stderr with exit code 2.

mod app;
mod bn;
mod gplvm;
mod grasp;
mod render;
mod run;
mod states;
mod streams;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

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
    /// Bayesian GP-LVM with the separation prior: fit, bound, assign (states).
    Gplvm {
        #[command(subcommand)]
        command: gplvm::GplvmCommand,
    },
    /// The interactive explorer, a window (the default command).
    App(app::AppArgs),
    /// The whole method on a dataset: states, network, evaluation, report, figures.
    Run(run::RunArgs),
    /// Ask a trained run: a stream's posterior given evidence, decoded samples.
    Infer(run::InferArgs),
    /// One figure of a trained run as PNG (headless).
    Render(render::RenderArgs),
    /// A dataset's rows through a trained run: each stream's states (a shard of a larger run).
    States(states::StatesArgs),
    /// The synthetic grasp world: the built-in stream data.
    Grasp {
        #[command(subcommand)]
        command: grasp::GraspCommand,
    },
    /// Worlds with known states and structure, for measuring recovery.
    Streams {
        #[command(subcommand)]
        command: streams::StreamsCommand,
    },
    /// Discrete Bayesian networks: score, learn, query, compare.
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
        Command::Streams { command } => streams::run(command),
        Command::App(a) => app::run(a),
        Command::Run(a) => run::run(a),
        Command::Render(a) => render::run(a),
        Command::Infer(a) => run::infer(a),
        Command::States(a) => states::run(a),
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

/// Progress of long work: a bar on stderr when stdout is a terminal (indicatif), and with
/// `--json` one JSON line on stderr per step instead — `{"stage", "done", "total",
/// "elapsed_s", "eta_s", "message"}`, at most one a second besides each stage's start and end —
/// so that a script (or the explorer) can follow a long run while stdout keeps the result.
pub struct Progress {
    bar: ProgressBar,
    json: bool,
    state: Mutex<Lines>,
}

/// What the JSON lines carry between steps.
struct Lines {
    stage: String,
    message: String,
    started: Instant,
    last: Option<Instant>,
}

impl Progress {
    /// Progress of `stage`, `total` steps long.
    pub fn new(stage: &str, total: u64, json: bool) -> Progress {
        let bar = ProgressBar::new(total);
        if json || !std::io::stdout().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} {msg} (ETA {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_message(stage.to_string());
        let progress = Progress {
            bar,
            json,
            state: Mutex::new(Lines {
                stage: stage.into(),
                message: String::new(),
                started: Instant::now(),
                last: None,
            }),
        };
        progress.line(true);
        progress
    }

    /// A new stage of the same work (its steps go on counting).
    pub fn stage(&self, stage: &str) {
        self.bar.set_message(stage.to_string());
        let mut s = self.state.lock().expect("not poisoned");
        s.stage = stage.into();
        s.message.clear();
        drop(s);
        self.line(true);
    }

    /// What the current step is doing (the bar's message; the next JSON line's).
    pub fn message(&self, message: String) {
        self.bar.set_message(message.clone());
        self.state.lock().expect("not poisoned").message = message;
    }

    /// `done` steps of the total are done.
    pub fn set_position(&self, done: u64) {
        self.bar.set_position(done);
        self.line(done >= self.bar.length().unwrap_or(0));
    }

    /// The work is over: the bar cleared, a last JSON line.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
        self.line(true);
    }

    /// One JSON line on stderr when `--json` was given: now when `force`, else at most one a
    /// second.
    fn line(&self, force: bool) {
        if !self.json {
            return;
        }
        let mut s = self.state.lock().expect("not poisoned");
        let now = Instant::now();
        if !force && s.last.is_some_and(|t| now - t < Duration::from_secs(1)) {
            return;
        }
        s.last = Some(now);
        let (done, total) = (self.bar.position(), self.bar.length().unwrap_or(0));
        let elapsed = (now - s.started).as_secs_f64();
        let eta = (done > 0).then(|| elapsed / done as f64 * total.saturating_sub(done) as f64);
        eprintln!(
            "{}",
            serde_json::json!({
                "stage": s.stage,
                "done": done,
                "total": total,
                "elapsed_s": (elapsed * 10.0).round() / 10.0,
                "eta_s": eta.map(|e| (e * 10.0).round() / 10.0),
                "message": s.message,
            })
        );
    }
}

/// Prints a JSON value on one line of stdout.
pub fn print_json(v: &serde_json::Value) {
    println!("{v}");
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    /// Every command's `--help` fits one screen: at most 24 rows of a 100-column terminal.
    #[test]
    fn every_help_fits_one_screen() {
        fn paths(cmd: &clap::Command, prefix: &[String], out: &mut Vec<Vec<String>>) {
            out.push(prefix.to_vec());
            for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
                let mut p = prefix.to_vec();
                p.push(sub.get_name().to_string());
                paths(sub, &p, out);
            }
        }
        let mut all = Vec::new();
        paths(&Cli::command(), &["latentbn".to_string()], &mut all);
        assert!(all.len() >= 15, "{all:?}");
        for path in all {
            // What the binary prints for `… --help`.
            let err = Cli::command()
                .try_get_matches_from(path.iter().map(String::as_str).chain(["--help"]))
                .unwrap_err();
            assert_eq!(err.kind(), clap::error::ErrorKind::DisplayHelp);
            let text = err.render().to_string();
            let rows: usize = text
                .lines()
                .map(|l| l.chars().count().div_ceil(100).max(1))
                .sum();
            assert!(
                rows <= 24,
                "`{} --help` takes {rows} rows:\n{text}",
                path.join(" ")
            );
        }
    }
}
