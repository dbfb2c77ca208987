//! Times the explorer's "Retrain STREAM" on a trained run, as the explorer's job does it, beside
//! the fresh refit of the same stream:
//!
//! - warm (what the explorer does): the stream's GP-LVM warm from its current fit, stopped at
//!   the plateau, its states, the network; then Table I at a glance (`ready`); then the
//!   comparison fit without the prior and the full evaluation (`complete`);
//! - fresh: the stream refitted from its PCA start with the configured iterations and its
//!   comparison fit, the network, the full evaluation — what the explorer did before.
//!
//! Both use the same configuration (the run's, with M set), so the states a retrain gives can
//! be compared with a fresh fit's: the adjusted Rand index of the stream's training states
//! between the two, and their bounds per fitted row.
//!
//!     cargo run --release --example retrain -- RUNDIR STREAM [M]
//!
//! RUNDIR is a `latentbn run` directory (its data and model.json). Prints one JSON line.

use latentbn::dataset::Dataset;
use latentbn::pipeline::discrete::discretise;
use latentbn::pipeline::recovery::adjusted_rand_index;
use latentbn::pipeline::{
    Extent, PipelineModel, Refit, complete_stream, config::EvidenceMode, evaluate, evaluate_to,
    retrain_stream,
};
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
    let go = |_: latentbn::pipeline::Event<'_>| ControlFlow::Continue(());
    let s = model.stream(stream).expect("a stream");

    let t = Instant::now();
    let mut warm = retrain_stream(&data, &config, &model, stream, Refit::Warm, &go).expect("warm");
    let fitted = t.elapsed().as_secs_f64();
    evaluate_to(&warm, &data, Extent::Glance, &|| true).expect("glance");
    let ready = t.elapsed().as_secs_f64();
    complete_stream(&data, &config, &mut warm, stream, &go).expect("complete");
    evaluate(&warm, &data).expect("evaluation");
    let complete = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let fresh = retrain_stream(&data, &config, &model, stream, Refit::Fresh, &go).expect("fresh");
    let fresh_fitted = t.elapsed().as_secs_f64();
    evaluate(&fresh, &data).expect("evaluation");
    let fresh_complete = t.elapsed().as_secs_f64();

    let rows = data.train_rows();
    let states = |m: &PipelineModel| discretise(&data, &rows, &m.models, EvidenceMode::Hard);
    let ari = adjusted_rand_index(&states(&warm).columns[s], &states(&fresh).columns[s]);
    let fit = |m: &PipelineModel| {
        let g = &m.models[s].as_ref().expect("continuous").gplvm;
        format!(
            "{{\"iters\": {}, \"stop\": \"{:?}\", \"elbo_per_row\": {:.5}, \"k\": {}}}",
            g.fit.iters,
            g.fit.stop,
            g.fit.elbo / g.fitted_rows() as f64,
            m.network.vars[s].card()
        )
    };
    println!(
        "{{\"stream\": \"{stream}\", \"m\": {}, \"warm\": {{\"fitted_s\": {fitted:.2}, \"ready_s\": {ready:.2}, \"complete_s\": {complete:.2}, \"fit\": {}}}, \"fresh\": {{\"fitted_s\": {fresh_fitted:.2}, \"complete_s\": {fresh_complete:.2}, \"fit\": {}}}, \"states_ari_warm_vs_fresh\": {ari:.4}}}",
        warm.models[s]
            .as_ref()
            .expect("continuous")
            .gplvm
            .params
            .m(),
        fit(&warm),
        fit(&fresh),
    );
}
