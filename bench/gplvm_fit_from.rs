//! Fits from given initial parameters (e.g. GPy's, written by bench/gpy_init.py), to compare
//! optimisers from the same start:
//!
//!     cargo run --release --example gplvm_fit_from -- DATA.txt PARAMS.json MAX_ITERS
//!
//! The data are standardised as `latentbn gplvm fit` does. Prints one JSON line.

use latentbn::gplvm::standardise::Standardisation;
use latentbn::gplvm::{FitOptions, Observations, Params, bound, fit};
use latentbn::table::read_numeric;
use std::ops::ControlFlow;
use std::time::Instant;

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let t = read_numeric(std::path::Path::new(&args[0])).expect("data");
    let init: Params =
        serde_json::from_str(&std::fs::read_to_string(&args[1]).expect("params")).expect("params");
    let iters: usize = args[2].parse().expect("iterations");
    let v = t.values.as_ref();
    let obs = Observations::new(Standardisation::of(v).apply(v));
    let start_elbo = bound(&obs, &init).expect("bound").elbo();
    let t0 = Instant::now();
    let opts = FitOptions {
        max_iters: iters,
        prior: None,
        plateau: None,
    };
    let f = fit(&obs, init, &opts, |_| ControlFlow::Continue(())).expect("fit");
    println!(
        "{{\"start_elbo\": {start_elbo}, \"elbo\": {}, \"iters\": {}, \"evaluations\": {}, \"seconds\": {}, \"stop\": \"{:?}\"}}",
        f.elbo,
        f.iters,
        f.evaluations,
        t0.elapsed().as_secs_f64(),
        f.stop
    );
}
