//! Times one bound+gradient evaluation of the Bayesian GP-LVM, for BENCHMARKS.md.
//!
//!     cargo run --release --example gplvm_eval -- oil DATA.txt Q M REPS
//!     cargo run --release --example gplvm_eval -- synthetic N D Q M REPS
//!
//! Parameters come from GPy's initialisation recipe (seed 0). Prints one JSON line with the
//! median seconds per evaluation and the bound.

use faer::Mat;
use latentbn::gplvm::{Observations, bound_and_gradient, pca_init};
use latentbn::table::read_numeric;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::time::Instant;

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize| -> usize { args[i].parse().expect("a number") };
    let (y, q, m, reps) = match args[0].as_str() {
        "oil" => {
            let t = read_numeric(std::path::Path::new(&args[1])).expect("oil data");
            (t.values, num(2), num(3), num(4))
        }
        "synthetic" => {
            let (n, d) = (num(1), num(2));
            let mut rng = StdRng::seed_from_u64(1);
            let y = Mat::from_fn(n, d, |i, j| {
                ((i as f64) * 1e-3 * (j + 1) as f64).sin() + 0.1 * rng.random::<f64>()
            });
            (y, num(3), num(4), num(5))
        }
        other => panic!("unknown data set {other}"),
    };
    let mut rng = StdRng::seed_from_u64(0);
    let p = pca_init(y.as_ref(), q, m, &mut rng);
    let obs = Observations::new(y);
    let mut times = Vec::new();
    let mut elbo = 0.0;
    for _ in 0..reps {
        let t = Instant::now();
        let (b, g) = bound_and_gradient(&obs, &p).expect("bound");
        times.push(t.elapsed().as_secs_f64());
        elbo = b.elbo() + 0.0 * g.kernel_variance;
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"n\": {}, \"q\": {q}, \"m\": {m}, \"median_s\": {}, \"min_s\": {}, \"elbo\": {elbo}}}",
        obs.n(),
        times[times.len() / 2],
        times[0]
    );
}
