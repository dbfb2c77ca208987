//! What the warm retrain's stopping rule costs: one stream of a trained run fitted warm at a
//! new M with the plateau rule off, recording after each optimiser step the objective
//! (bound + prior, per fitted row) and every `EVERY` steps the fitted rows' hard states (ψ1)
//! and their agreement (adjusted Rand index) with the states at the cap. From the trace it
//! then applies plateau rules of several tolerances, as `WARM_STOP` would stop, and prints for
//! each: the step it stops at, the seconds to that step, the objective per row it gives up
//! against the cap, and the ARI of its states with the cap's.
//!
//!     cargo run --release --example warm_stop -- RUNDIR STREAM M [CAP]
//!
//! Prints JSON lines: one per rule, then one summary line.

use latentbn::dataset::Dataset;
use latentbn::gplvm::assign;
use latentbn::gplvm::model::{WARM_STOP, WarmStop};
use latentbn::pipeline::PipelineModel;
use latentbn::pipeline::recovery::adjusted_rand_index;
use std::ops::ControlFlow;
use std::time::Instant;

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

const EVERY: usize = 10;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let run = std::path::Path::new(&args[0]);
    let stream = &args[1];
    let m: usize = args[2].parse().expect("M");
    let cap: usize = args.get(3).map_or(1000, |c| c.parse().expect("CAP"));
    let model = PipelineModel::load(&run.join("model.json")).expect("model.json");
    let _ = Dataset::load(&run.join("data")).expect("RUNDIR/data");
    let s = model.stream(stream).expect("a stream");
    let g = &model.models[s].as_ref().expect("continuous").gplvm;
    let opts = latentbn::gplvm::model::TrainOptions {
        inducing: m,
        max_iters: cap,
        ..g.options.clone()
    };
    let never = WarmStop {
        window: usize::MAX,
        per_row: 0.0,
    };
    let start = Instant::now();
    let mut objective = Vec::new();
    let mut seconds = Vec::new();
    let mut states: Vec<(usize, Vec<u32>)> = Vec::new();
    let warm = g
        .train_warm(&opts, never, |p| {
            objective.push(p.elbo + p.log_prior);
            seconds.push(start.elapsed().as_secs_f64());
            if p.iter % EVERY == 0 {
                let hard = assign(p.params).hard.iter().map(|&k| k as u32).collect();
                states.push((p.iter, hard));
            }
            ControlFlow::Continue(())
        })
        .expect("warm fit");
    let rows = warm.fitted_rows() as f64;
    let last = states.last().expect("states").1.clone();
    let end = *objective.last().expect("a step");
    for (window, per_row) in [
        (20, 1e-5),
        (WARM_STOP.window, WARM_STOP.per_row),
        (20, 3e-4),
        (20, 1e-3),
        (20, 3e-3),
        (10, 1e-3),
        (50, 1e-3),
    ] {
        // The first step k ≥ window whose objective rose by at most per_row · rows over the
        // window (`objective[k - 1]` is after step k).
        let stop = (window..=objective.len())
            .find(|&k| {
                let before = if k == window {
                    f64::NEG_INFINITY
                } else {
                    objective[k - 1 - window]
                };
                objective[k - 1] - before <= per_row * rows
            })
            .unwrap_or(objective.len());
        let near = states
            .iter()
            .rev()
            .find(|(i, _)| *i <= stop)
            .map(|(_, h)| h.clone())
            .unwrap_or_else(|| last.clone());
        println!(
            "{{\"window\": {window}, \"per_row\": {per_row:e}, \"stops_at\": {stop}, \"seconds\": {:.2}, \"objective_lost_per_row\": {:.5}, \"states_ari_vs_cap\": {:.4}}}",
            seconds[stop - 1],
            (end - objective[stop - 1]) / rows,
            adjusted_rand_index(&near, &last)
        );
    }
    println!(
        "{{\"stream\": \"{stream}\", \"m_from\": {}, \"m\": {m}, \"cap\": {cap}, \"steps\": {}, \"seconds\": {:.2}, \"objective_per_row_start\": {:.5}, \"objective_per_row_end\": {:.5}}}",
        g.params.m(),
        objective.len(),
        seconds.last().copied().unwrap_or(0.0),
        objective[0] / rows,
        end / rows
    );
}
