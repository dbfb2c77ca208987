//! Frame times of the explorer at its default window size (1280 × 800) on the default settings
//! (the built-in grasp world, the default configuration), driven headless by egui_kittest:
//! while the worker trains (the latent space moving) and afterwards on each view.
//!
//!     cargo run --release --example app_frames
//!
//! "cpu" is the frame's CPU work as eframe does it: the egui pass (our panels, egui layout:
//! `Harness::step`) plus tessellating its shapes into triangles. "cpu + render" adds drawing
//! the frame with wgpu and reading it back (`Harness::render`) on whatever adapter wgpu picks —
//! lavapipe on a machine without a GPU, which makes that number a software-rendering bound.

use egui_kittest::Harness;
use latentbn::app::{Explorer, Settings, View};

#[path = "frame.rs"]
mod frame;
use frame::cpu_frame;
use std::time::{Duration, Instant};

fn summary(name: &str, ms: &mut [f64]) {
    ms.sort_by(f64::total_cmp);
    let q = |f: f64| ms[((ms.len() - 1) as f64 * f).round() as usize];
    println!(
        "{name:<34} frames {:>5}  median {:>6.2} ms  p95 {:>6.2} ms  max {:>7.2} ms",
        ms.len(),
        q(0.5),
        q(0.95),
        q(1.0)
    );
}

fn main() {
    let dir = std::env::temp_dir().join(format!("latentbn-app-frames-{}", std::process::id()));
    let settings = Settings {
        workdir: dir.join("world"),
        ..Settings::default()
    };
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, e: &mut Explorer| e.ui(ui), Explorer::new(settings));
    let (mut ui_ms, mut full_ms) = (Vec::new(), Vec::new());
    let start = Instant::now();
    let mut k = 0;
    while h.state().training() {
        ui_ms.push(cpu_frame(&mut h));
        // Every tenth frame also drawn, so training is sampled throughout.
        if k % 10 == 0 {
            let t = Instant::now();
            h.step();
            h.render().expect("a frame");
            full_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        k += 1;
        std::thread::sleep(Duration::from_millis(16));
    }
    println!(
        "trained in {:.1} s; adapter for drawing: wgpu default (kittest)",
        start.elapsed().as_secs_f64()
    );
    summary("training: cpu", &mut ui_ms);
    summary("training: cpu + render", &mut full_ms);
    for (view, name) in [
        (View::Latent, "latent"),
        (View::Network, "network"),
        (View::Confusion, "Table I"),
        (View::Affordance, "affordances"),
    ] {
        h.state_mut().settings.view = view;
        h.step(); // the first frame of a view builds its caches
        let (mut ui_ms, mut full_ms) = (Vec::new(), Vec::new());
        for _ in 0..60 {
            ui_ms.push(cpu_frame(&mut h));
        }
        for _ in 0..10 {
            let t = Instant::now();
            h.step();
            h.render().expect("a frame");
            full_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        summary(&format!("{name}: cpu"), &mut ui_ms);
        summary(&format!("{name}: cpu + render"), &mut full_ms);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
