//! `latentbn states`: a dataset's rows through a trained run — each continuous stream's rows
//! placed with its fitted GP-LVM, every stream as its states. A shard of a larger data set is
//! placed this way, apart from the others; the shards' states, concatenated, are the data a
//! network of them all learns from (`latentbn bn learn --csv`; docs/scale.md).

use clap::{Args, ValueEnum};
use latentbn::dataset::Dataset;
use latentbn::fsutil::write_atomic;
use latentbn::pipeline::PipelineModel;
use latentbn::pipeline::config::EvidenceMode;
use latentbn::pipeline::discrete::place_rows;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct StatesArgs {
    /// A run directory written by `latentbn run` (or its model.json).
    #[arg(long, value_name = "RUNDIR")]
    model: PathBuf,
    /// A dataset with the run's streams: a shard of rows, or new rows.
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Which rows: all, train (outside the test split) or test.
    #[arg(long, value_enum, default_value = "all", hide_possible_values = true)]
    rows: Rows,
    /// Where to write the states: CSV of state names, one row per data row.
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    /// Print `{"rows", "streams", "seconds", "out"}`.
    #[arg(long)]
    json: bool,
}

/// Which rows of the dataset.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Rows {
    All,
    Train,
    Test,
}

pub fn run(a: StatesArgs) -> anyhow::Result<()> {
    let model = PipelineModel::load(&super::run::model_path(&a.model))?;
    let data = Dataset::load(&a.data)?;
    model
        .check_data(&data)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.data.display()))?;
    let rows: Vec<usize> = match a.rows {
        Rows::All => (0..data.rows).collect(),
        Rows::Train => data.train_rows(),
        Rows::Test => data.manifest.split.test.clone(),
    };
    let started = Instant::now();
    let states = place_rows(&model, &data, &rows, EvidenceMode::Hard)?;
    write_atomic(&a.out, states.to_csv().as_bytes())?;
    let seconds = started.elapsed().as_secs_f64();
    if a.json {
        super::print_json(&json!({
            "rows": rows.len(),
            "streams": states.vars.len(),
            "seconds": seconds,
            "out": a.out.display().to_string(),
        }));
    } else {
        println!(
            "{} rows of {} streams in {seconds:.1} s -> {}",
            rows.len(),
            states.vars.len(),
            a.out.display()
        );
    }
    Ok(())
}
