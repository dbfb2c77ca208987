//! `latentbn streams …`: multi-stream worlds whose truth is known (states and structure).

use super::print_json;
use clap::{Args, Subcommand};
use latentbn::dataset::StreamKind;
use latentbn::synthetic::{SyntheticConfig, generate};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub enum StreamsCommand {
    /// Generate a world with known states and structure as a dataset directory.
    Generate(GenerateArgs),
}

/// `A-B` (or `A`): an inclusive range.
fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("'{s}' is not a range such as 2-8");
    let (a, b) = s.split_once('-').unwrap_or((s, s));
    let a = a.trim().parse().map_err(|_| bad())?;
    let b = b.trim().parse().map_err(|_| bad())?;
    Ok((a, b))
}

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// Output: streams.json, streams.csv, truth.csv, truth.bif (created).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Number of streams S (one variable each).
    #[arg(long, value_name = "S", default_value_t = SyntheticConfig::default().streams)]
    streams: usize,
    /// Number of rows N.
    #[arg(long, value_name = "N", default_value_t = SyntheticConfig::default().rows)]
    rows: usize,
    /// Seed of everything drawn.
    #[arg(long, value_name = "X", default_value_t = SyntheticConfig::default().seed)]
    seed: u64,
    /// Range of each variable's number of states.
    #[arg(long, value_name = "A-B", value_parser = parse_range, default_value = "2-8")]
    states: (usize, usize),
    /// Range of a continuous stream's dimension D.
    #[arg(long, value_name = "A-B", value_parser = parse_range, default_value = "2-10")]
    dims: (usize, usize),
    /// Range of its clusters' latent dimension Q (≤ D).
    #[arg(long, value_name = "A-B", value_parser = parse_range, default_value = "1-3")]
    latent: (usize, usize),
    /// Largest number of parents of a variable.
    #[arg(long, value_name = "K", default_value_t = SyntheticConfig::default().max_parents)]
    max_parents: usize,
    /// Share of the streams observed as discrete.
    #[arg(long, value_name = "F", default_value_t = SyntheticConfig::default().discrete_fraction)]
    discrete_fraction: f64,
    /// Least distance of cluster centres, in cluster sds.
    #[arg(long, value_name = "X", default_value_t = SyntheticConfig::default().separation)]
    separation: f64,
    /// Nonlinear part of the map, relative to the linear.
    #[arg(long, value_name = "W", default_value_t = SyntheticConfig::default().warp)]
    warp: f64,
    /// Noise, as a fraction of each column's sd.
    #[arg(long, value_name = "X", default_value_t = SyntheticConfig::default().noise)]
    noise: f64,
    /// Dirichlet concentration of the CPT rows.
    #[arg(long, value_name = "A", default_value_t = SyntheticConfig::default().concentration)]
    concentration: f64,
    /// Share of the rows held out for testing.
    #[arg(long, value_name = "F", default_value_t = SyntheticConfig::default().test_fraction)]
    test_fraction: f64,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(command: StreamsCommand) -> anyhow::Result<()> {
    match command {
        StreamsCommand::Generate(a) => generate_cmd(a),
    }
}

fn generate_cmd(a: GenerateArgs) -> anyhow::Result<()> {
    let config = SyntheticConfig {
        streams: a.streams,
        rows: a.rows,
        seed: a.seed,
        max_parents: a.max_parents,
        states: a.states,
        dims: a.dims,
        latent: a.latent,
        discrete_fraction: a.discrete_fraction,
        separation: a.separation,
        warp: a.warp,
        noise: a.noise,
        concentration: a.concentration,
        test_fraction: a.test_fraction,
    };
    let started = Instant::now();
    let data = generate(&config).map_err(anyhow::Error::msg)?;
    data.save(&a.out)?;
    let seconds = started.elapsed().as_secs_f64();
    let m = &data.manifest;
    let continuous = m
        .streams
        .iter()
        .filter(|s| s.kind == StreamKind::Continuous)
        .count();
    if a.json {
        print_json(&json!({
            "out": a.out.display().to_string(),
            "streams": m.streams.len(),
            "continuous": continuous,
            "rows": data.rows,
            "test_rows": m.split.test.len(),
            "edges": m.structure.len(),
            "seconds": seconds,
        }));
    } else {
        println!(
            "{} streams ({continuous} continuous), {} rows ({} held out), {} true edges in {seconds:.2} s -> {}",
            m.streams.len(),
            data.rows,
            m.split.test.len(),
            m.structure.len(),
            a.out.display()
        );
    }
    Ok(())
}
