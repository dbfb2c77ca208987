//! Figure timings: the latent variance background (100 × 100 grid, M = 50) and exporting every
//! figure of a run.
//!
//!     cargo run --release --example figures -- [RUNDIR]
//!
//! The first number fits a model to the oil data (tests/fixtures/oil, 50 iterations); the second
//! needs a run directory from `latentbn run`.

use latentbn::figures::headless::Headless;
use latentbn::figures::latent::LatentView;
use latentbn::figures::{Run, export_all};
use latentbn::gplvm::GplvmModel;
use latentbn::gplvm::model::TrainOptions;
use std::ops::ControlFlow;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let oil = std::path::Path::new("tests/fixtures/oil/DataTrn.txt");
    anyhow::ensure!(oil.is_file(), "{} is missing", oil.display());
    let table = latentbn::table::read_numeric(oil)?;
    let opts = TrainOptions {
        latent_dim: 2,
        inducing: 50,
        max_iters: 50,
        seed: 0,
        prior: None,
        standardise: true,
        fit_rows: None,
    };
    let model = GplvmModel::train(table.columns.clone(), table.values.as_ref(), &opts, |_| {
        ControlFlow::Continue(())
    })?;
    let post = model.posterior().map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut times = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        let v = LatentView::with_posterior(&model, &post, "oil", 100);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(v.log_variance.len(), 10_000);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "latent grid 100x100, M=50, Q=2, N={}: median {:.2} ms, min {:.2} ms",
        model.params.n(),
        times[10],
        times[0]
    );

    if let Some(dir) = std::env::args().nth(1) {
        let dir = std::path::PathBuf::from(dir);
        let model = latentbn::pipeline::PipelineModel::load(&dir.join("model.json"))?;
        let evaluation: latentbn::pipeline::Evaluation =
            serde_json::from_str(&std::fs::read_to_string(dir.join("evaluation.json"))?)?;
        let data_dir = dir.join("data");
        let data = latentbn::dataset::Dataset::load(&data_dir)?;
        let run = Run {
            model: &model,
            evaluation: &evaluation,
            data: Some((&data, data_dir.as_path())),
        };
        let t = Instant::now();
        let mut h = Headless::new()?;
        let setup = t.elapsed().as_secs_f64();
        let out = std::env::temp_dir().join("latentbn-bench-figures");
        let written = export_all(&mut h, &run, &out)?;
        println!(
            "exported {} figures in {:.2} s (device setup {:.2} s) on {}",
            written.len(),
            t.elapsed().as_secs_f64(),
            setup,
            h.adapter()
        );
    }
    Ok(())
}
