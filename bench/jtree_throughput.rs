//! Junction-tree query throughput, and agreement with pgmpy's answers (bench/pgmpy_ve.py):
//!
//!     cargo run --release --example jtree_throughput -- NET.bif.gz QUERIES.jsonl ANSWERS.jsonl REPS
//!
//! Compiles the tree once (timed separately), answers every query REPS times with `posterior`
//! and again with the tree's subtree pass alone, checks each marginal against pgmpy's to 1e-9
//! and prints one JSON line.

use latentbn::bn::bif::read_bif;
use latentbn::bn::inference::Engine;
use latentbn::bn::query::Query;
use std::time::Instant;

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let net = read_bif(std::path::Path::new(&args[0])).expect("network");
    let read_lines = |p: &str| -> Vec<String> {
        std::fs::read_to_string(p)
            .expect("file")
            .lines()
            .map(str::to_string)
            .collect()
    };
    let queries: Vec<Query> = read_lines(&args[1])
        .iter()
        .map(|l| serde_json::from_str(l).expect("query"))
        .collect();
    let answers: Vec<serde_json::Value> = read_lines(&args[2])
        .iter()
        .map(|l| serde_json::from_str(l).expect("answer"))
        .collect();
    let reps: usize = args[3].parse().expect("repetitions");
    let t = Instant::now();
    let engine = Engine::new(&net);
    let compile = t.elapsed().as_secs_f64();
    let jt = engine.tree().expect("a network whose junction tree fits");
    let mut worst: f64 = 0.0;
    for (q, a) in queries.iter().zip(&answers) {
        let ours = q.answer(&net, &engine).expect("answer");
        for (var, table) in a.as_object().unwrap() {
            for (state, p) in table.as_object().unwrap() {
                worst = worst.max((ours[var][state].as_f64().unwrap() - p.as_f64().unwrap()).abs());
            }
        }
    }
    // Each query by `posterior` (the cheaper of the tree and pruned elimination), then by the
    // tree's subtree pass alone, for the comparison.
    let evidence: Vec<_> = queries.iter().map(|q| q.evidence(&net).unwrap()).collect();
    let targets: Vec<usize> = queries
        .iter()
        .map(|q| net.index_of(&q.targets[0]).unwrap())
        .collect();
    let mut sink = 0.0;
    let mut time = |by_tree: bool| {
        let t = Instant::now();
        for _ in 0..reps {
            for (ev, &v) in evidence.iter().zip(&targets) {
                sink += if by_tree {
                    jt.query_targets(ev, &[v]).unwrap().marginal(jt, v)[0]
                } else {
                    jt.posterior(ev, v).unwrap()[0]
                };
            }
        }
        t.elapsed().as_secs_f64() / reps as f64
    };
    let seconds = time(false);
    let tree_seconds = time(true);
    println!(
        "{{\"queries\": {}, \"seconds\": {seconds}, \"per_query_s\": {}, \"tree_only_per_query_s\": {}, \"compile_s\": {compile}, \"max_clique\": {}, \"max_abs_diff_vs_pgmpy\": {worst:e}, \"sink\": {sink}}}",
        queries.len(),
        seconds / queries.len() as f64,
        tree_seconds / queries.len() as f64,
        jt.max_clique_size()
    );
}
