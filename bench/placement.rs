//! How the placement of new rows (q(x*) with the model fixed, `Posterior::infer`, one row at a
//! time) is done, measured on a run's test rows (issue 29) against the full optimisation (each
//! row to a tight tolerance): today's stopping rule and looser ones.
//! Per continuous stream and variant: time, mean per-row bound, the share of rows whose bound
//! is within 1e-3 of the full optimisation's (or above it) and whose hard state is the same;
//! and the nearest-row lookup of the starts, by the vantage-point tree and by a scan of every
//! training row (time each, and whether they agree on every row).
//!
//!     cargo run --release --example placement -- RUNDIR DATADIR [OTHER_RUNDIR]
//!
//! RUNDIR is a `latentbn run` directory (its model.json), DATADIR the dataset it was run on.
//! Prints one JSON line per stream. With OTHER_RUNDIR — a run of the same data with the same
//! fits by another binary (the one before a change of placement) — it also compares the
//! training rows placed beyond each fit's subset: the share whose bound under RUNDIR's q(x) is
//! within 1e-3 of OTHER_RUNDIR's or above, and whose state (by RUNDIR's states) is the same.

use faer::Mat;
use latentbn::dataset::Dataset;
use latentbn::gplvm::model::PLACE_ITERS;
use latentbn::gplvm::place::RowPlacer;
use latentbn::nearest::{NearestRows, mean_square_gap};
use latentbn::optim::LbfgsOptions;
use latentbn::pipeline::PipelineModel;
use latentbn::pipeline::discrete::rows_of;
use std::time::Instant;

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let model = PipelineModel::load(&std::path::Path::new(&args[0]).join("model.json"))
        .expect("RUNDIR/model.json");
    let data = Dataset::load(std::path::Path::new(&args[1])).expect("DATADIR");
    let other = args.get(2).map(|d| {
        PipelineModel::load(&std::path::Path::new(d).join("model.json")).expect("OTHER_RUNDIR")
    });
    let test = &data.manifest.split.test;
    for (s, m) in model.models.iter().enumerate() {
        let Some(m) = m else { continue };
        let g = &m.gplvm;
        let y = g.model_space(rows_of(&data, s, test).as_ref());
        let post = g.posterior().expect("posterior");
        let place = |opts: &LbfgsOptions| {
            let t = Instant::now();
            let (mean, var) = post.infer_with(y.as_ref(), g.y.as_ref(), &g.params, opts);
            (mean, var, t.elapsed().as_secs_f64())
        };
        let today = LbfgsOptions {
            max_iters: PLACE_ITERS,
            ..LbfgsOptions::default()
        };
        let variants = [
            // The reference: each row optimised to a tight tolerance.
            (
                "full",
                LbfgsOptions {
                    max_iters: 2000,
                    grad_tol: 1e-9,
                    rel_tol: 1e-15,
                    ..LbfgsOptions::default()
                },
            ),
            ("today", today),
            (
                "50 iterations",
                LbfgsOptions {
                    max_iters: 50,
                    ..today
                },
            ),
            (
                "30 iterations",
                LbfgsOptions {
                    max_iters: 30,
                    ..today
                },
            ),
            (
                "gradient 1e-3",
                LbfgsOptions {
                    grad_tol: 1e-3,
                    rel_tol: 1e-6,
                    ..today
                },
            ),
        ];
        let placed: Vec<(Mat<f64>, Mat<f64>, f64)> =
            variants.iter().map(|(_, o)| place(o)).collect();
        let placer = RowPlacer::new(&post);
        let row = |m: &Mat<f64>, i: usize| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>();
        let bounds: Vec<Vec<f64>> = placed
            .iter()
            .map(|(mean, var, _)| {
                (0..test.len())
                    .map(|i| placer.bound(&row(&y, i), &row(mean, i), &row(var, i)).0)
                    .collect()
            })
            .collect();
        let states: Vec<Vec<usize>> = placed
            .iter()
            .map(|(m, v, _)| g.assign_latent(m.as_ref(), v.as_ref()).hard)
            .collect();
        let n = test.len() as f64;
        let mut fields = vec![
            format!("\"stream\": \"{}\"", data.manifest.streams[s].name),
            format!("\"train_rows\": {}", g.y.nrows()),
            format!("\"test_rows\": {}", test.len()),
        ];
        for (v, (name, _)) in variants.iter().enumerate() {
            let mean: f64 = bounds[v].iter().sum::<f64>() / n;
            let within = (0..test.len())
                .filter(|&i| bounds[v][i] >= bounds[0][i] - 1e-3)
                .count() as f64
                / n;
            let same = (0..test.len())
                .filter(|&i| states[v][i] == states[0][i])
                .count() as f64
                / n;
            fields.push(format!(
                "\"{name}\": {{\"s\": {:.2}, \"mean_row_bound\": {mean:.4}, \"rows_within_1e3_of_full\": {within:.4}, \"same_state_as_full\": {same:.4}}}",
                placed[v].2
            ));
        }
        let t = Instant::now();
        let index = NearestRows::of_matrix(g.y.as_ref());
        let tree: Vec<usize> = (0..test.len())
            .map(|i| index.nearest(&row(&y, i), 1)[0].1)
            .collect();
        let tree_s = t.elapsed().as_secs_f64();
        let flat: Vec<f64> = (0..g.y.nrows()).flat_map(|r| row(&g.y, r)).collect();
        let t = Instant::now();
        let scan: Vec<usize> = (0..test.len())
            .map(|i| {
                let q = row(&y, i);
                flat.chunks(q.len().max(1))
                    .enumerate()
                    .map(|(r, train)| (mean_square_gap(&q, train), r))
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or(0, |h| h.1)
            })
            .collect();
        fields.push(format!(
            "\"nearest\": {{\"tree_s\": {tree_s:.3}, \"scan_s\": {:.3}, \"agree\": {}}}",
            t.elapsed().as_secs_f64(),
            tree == scan
        ));
        if let Some(other) = &other {
            fields.push(compare_training_rows(m, other.models[s].as_ref(), &placer));
        }
        println!("{{{}}}", fields.join(", "));
    }
}

/// The training rows' q(x) of `m` against those of `other` (the same stream of another run):
/// a JSON field.
fn compare_training_rows(
    m: &latentbn::pipeline::model::StreamModel,
    other: Option<&latentbn::pipeline::model::StreamModel>,
    placer: &RowPlacer<'_>,
) -> String {
    let (g, Some(o)) = (&m.gplvm, other.map(|o| &o.gplvm)) else {
        return "\"training_rows\": \"not in the other run\"".into();
    };
    if g.params.z != o.params.z || g.y.nrows() != o.y.nrows() {
        return "\"training_rows\": \"the other run's fit differs\"".into();
    }
    let row = |x: &Mat<f64>, i: usize| (0..x.ncols()).map(|j| x[(i, j)]).collect::<Vec<_>>();
    let (p, q) = (&g.params, &o.params);
    let states =
        |p: &latentbn::gplvm::Params| m.assign_latent(p.x_mean.as_ref(), p.x_var.as_ref()).hard;
    let (mine, theirs) = (states(p), states(q));
    let (mut placed, mut within, mut same) = (0usize, 0usize, 0usize);
    for i in 0..g.y.nrows() {
        let (a, b) = (
            (row(&p.x_mean, i), row(&p.x_var, i)),
            (row(&q.x_mean, i), row(&q.x_var, i)),
        );
        if a == b {
            continue; // a fitted row: the same q(x) in both runs
        }
        placed += 1;
        let y = row(&g.y, i);
        let (va, vb) = (
            placer.bound(&y, &a.0, &a.1).0,
            placer.bound(&y, &b.0, &b.1).0,
        );
        within += usize::from(va >= vb - 1e-3);
        same += usize::from(mine[i] == theirs[i]);
    }
    let share = |k: usize| k as f64 / placed.max(1) as f64;
    format!(
        "\"training_rows\": {{\"placed\": {placed}, \"within_1e3_or_above\": {:.5}, \"same_state\": {:.5}}}",
        share(within),
        share(same)
    )
}
