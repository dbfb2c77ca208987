//! Times the explorer's "Retrain STREAM" on a trained run: one stream's GP-LVM (and its fit
//! without the prior), the choice of every stream's number of states, the network.
//!
//!     cargo run --release --example retrain -- RUNDIR STREAM [M]
//!
//! RUNDIR is a `latentbn run` directory (its data and model.json). Prints one JSON line.

use latentbn::dataset::Dataset;
use latentbn::pipeline::{PipelineModel, retrain_stream};
use std::ops::ControlFlow;
use std::time::Instant;

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let run = std::path::Path::new(&args[0]);
    let stream = &args[1];
    let model = PipelineModel::load(&run.join("model.json")).expect("model.json");
    let data = Dataset::load(&run.join("data")).expect("RUNDIR/data");
    let mut config = model.config.clone();
    if let Some(m) = args.get(2) {
        config.stream_overrides_mut(stream).inducing = Some(m.parse().expect("M"));
    }
    let t = Instant::now();
    let new = retrain_stream(&data, &config, &model, stream, &|_| {
        ControlFlow::Continue(())
    })
    .expect("retrain");
    let s = new.stream(stream).expect("a stream");
    println!(
        "{{\"stream\": \"{stream}\", \"m\": {}, \"k\": {}, \"seconds\": {}}}",
        new.models[s].as_ref().expect("continuous").gplvm.params.m(),
        new.network.vars[s].card(),
        t.elapsed().as_secs_f64()
    );
}
