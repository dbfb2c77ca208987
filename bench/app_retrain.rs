//! What a user of the explorer waits for, on the default settings (the built-in grasp world,
//! the default configuration), driven headless by egui_kittest with a frame every 16 ms as
//! the window draws them (the frames' CPU work only, no software rasterisation):
//!
//! 1. a first launch: until the first stream is listed, until ready, until complete;
//! 2. a second launch (`Explorer::resume`, what `latentbn app` does): until ready;
//! 3. *Retrain STREAM* at a new M: until its crosses first move, until ready (K and Table I
//!    there), until complete (its fit without the prior, the comparisons, Fig. 2).
//!
//!     cargo run --release --example app_retrain -- [STREAM [M]]
//!
//! Prints one JSON line of seconds.

use egui_kittest::Harness;
use latentbn::app::{Explorer, Settings};
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn harness(e: Explorer) -> Harness<'static, Explorer> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, e: &mut Explorer| e.ui(ui), e)
}

/// Frames until `done` holds; seconds since `start`. Each new stage of the job is written to
/// stderr with its time (where the wait goes).
fn until(h: &mut Harness<'_, Explorer>, start: Instant, done: impl Fn(&Explorer) -> bool) -> f64 {
    let mut last = String::new();
    while !done(h.state()) {
        if let latentbn::app::Status::Training { stage, .. } = &h.state().status
            && *stage != last
        {
            eprintln!("{:7.2} s  {stage}", start.elapsed().as_secs_f64());
            last.clone_from(stage);
        }
        assert!(
            start.elapsed() < Duration::from_secs(1200),
            "no end in sight"
        );
        if let latentbn::app::Status::Failed(m) = &h.state().status {
            panic!("the job failed: {m}");
        }
        h.step();
        std::thread::sleep(Duration::from_millis(16));
    }
    start.elapsed().as_secs_f64()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let stream = args.first().map_or("dir", String::as_str).to_string();
    let m: usize = args.get(1).map_or(24, |m| m.parse().expect("M"));
    let dir = std::env::temp_dir().join(format!("latentbn-app-retrain-{}", std::process::id()));
    let settings = Settings {
        workdir: dir.join("world"),
        ..Settings::default()
    };

    let start = Instant::now();
    let mut h = harness(Explorer::new(settings));
    let first_stream = until(&mut h, start, |e| !e.streams_so_far().is_empty());
    let first_ready = until(&mut h, start, |e| e.trained.is_some() && !e.training());
    let first_complete = until(&mut h, start, |e| !e.working());
    let settings = h.state().settings.clone();
    drop(h);

    let start = Instant::now();
    let mut h = harness(Explorer::resume(settings));
    let second_ready = until(&mut h, start, |e| e.trained.is_some() && !e.working());
    let before = h.state().trained.clone().expect("a run");
    let s = before.model.stream(&stream).expect("a stream");
    let m0 = before.model.models[s]
        .as_ref()
        .expect("continuous")
        .gplvm
        .params
        .m();

    h.state_mut()
        .settings
        .config
        .stream_overrides_mut(&stream)
        .inducing = Some(m);
    let start = Instant::now();
    h.state_mut().retrain_stream(&stream);
    let crosses = until(&mut h, start, |e| e.live_view(&stream).is_some());
    // The inducing points owning rows (K at most) come with the crosses; the first count.
    let in_use = h.state().live_in_use(&stream).unwrap_or(0);
    let ready = until(&mut h, start, |e| !e.training());
    let after = h.state().trained.clone().expect("a run");
    let k = after.model.network.vars[s].card();
    let complete = until(&mut h, start, |e| !e.working());
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "{{\"first_launch\": {{\"first_stream_listed_s\": {first_stream:.1}, \"ready_s\": {first_ready:.1}, \"complete_s\": {first_complete:.1}}}, \"second_launch_ready_s\": {second_ready:.2}, \"retrain\": {{\"stream\": \"{stream}\", \"m\": [{m0}, {m}], \"k\": [{}, {k}], \"crosses_move_s\": {crosses:.2}, \"k_at_most_first\": {in_use}, \"ready_s\": {ready:.2}, \"complete_s\": {complete:.2}}}}}",
        before.model.network.vars[s].card()
    );
}
