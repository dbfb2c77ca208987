//! A large run opened in the explorer (issue 41, item 4), driven headless by egui_kittest at
//! the default window size (1280 × 800): time to a loaded run and to the first drawn latent
//! view, the peak memory, and the frame's CPU time (the egui pass plus tessellation, as
//! eframe does it) while hovering, panning and zooming the latent view; a screenshot of the
//! window drawn by wgpu.
//!
//!     cargo run --release --example app_large -- RUNDIR [STREAM] [SHOT.png]
//!
//! RUNDIR is a `latentbn run` directory with its data (for example 10⁶ rows:
//! `latentbn streams generate --streams 10 --rows 1000000 --seed 5 --out DATA` then
//! `latentbn run --data DATA --out RUNDIR --no-comparison --no-figures`). Prints one JSON line.

use egui::{Event, PointerButton, Pos2};
use egui_kittest::Harness;
use latentbn::app::{Explorer, Settings, Status, View};
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[path = "frame.rs"]
mod frame;
use frame::cpu_frame;

/// Median and worst of `ms`.
fn spread(ms: &mut [f64]) -> (f64, f64) {
    ms.sort_by(f64::total_cmp);
    (ms[ms.len() / 2], ms[ms.len() - 1])
}

/// The process's peak resident memory (VmHWM), MB.
fn peak_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn moved(h: &mut Harness<'_, Explorer>, at: Pos2) {
    h.event(Event::PointerMoved(at));
}

fn button(h: &mut Harness<'_, Explorer>, at: Pos2, pressed: bool) {
    h.event(Event::PointerButton {
        pos: at,
        button: PointerButton::Primary,
        pressed,
        modifiers: Default::default(),
    });
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let run = std::path::PathBuf::from(args.first().expect("usage: app_large RUNDIR [STREAM]"));
    let dir = std::env::temp_dir().join(format!("latentbn-app-large-{}", std::process::id()));
    let settings = Settings {
        workdir: dir.join("world"),
        view: View::Latent,
        ..Settings::default()
    };
    let start = Instant::now();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(
            |ui, e: &mut Explorer| e.ui(ui),
            Explorer::with_run(settings, run.clone()),
        );
    // When each part of the load was first reported (the status bar's detail).
    let mut parts: Vec<(String, f64)> = Vec::new();
    while h.state().trained.is_none() || h.state().working() {
        match &h.state().status {
            Status::Failed(m) => panic!("{}: {m}", run.display()),
            Status::Training { stage, detail, .. } => {
                let part = detail.as_deref().map_or(stage.as_str(), |d| {
                    d.rsplit_once(' ').map_or(d, |(p, _)| {
                        p.trim_end_matches(|c: char| c.is_ascii_digit() || c == ' ')
                    })
                });
                if parts.last().is_none_or(|(p, _)| p != part) {
                    parts.push((part.to_string(), start.elapsed().as_secs_f64()));
                }
            }
            _ => {}
        }
        assert!(
            start.elapsed() < Duration::from_secs(900),
            "no end in sight"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(16));
    }
    let loaded = start.elapsed().as_secs_f64();
    let t = h.state().trained.clone().expect("a run");
    let stream = args
        .get(1)
        .filter(|s| !s.is_empty())
        .cloned()
        .unwrap_or_else(|| {
            let s = (0..t.model.streams.len())
                .find(|&s| t.model.models[s].is_some())
                .expect("a continuous stream");
            t.model.streams[s].name.clone()
        });
    let s = t.model.stream(&stream).expect("the stream");
    let rows = t.rows.len();
    h.state_mut().settings.stream = Some(stream.clone());
    let first = Instant::now();
    while h.state().latent.view(s, true).is_none() {
        h.step();
    }
    h.step();
    let drawn = start.elapsed().as_secs_f64();
    let first_frame = first.elapsed().as_secs_f64();

    let centre = h.state().latent.plot_rect(s, true).expect("drawn").center();
    let mut hover = Vec::new();
    for k in 0..60 {
        moved(
            &mut h,
            centre + egui::vec2((k % 20) as f32 * 3.0, (k / 20) as f32 * 3.0),
        );
        hover.push(cpu_frame(&mut h));
    }
    let mut pan = Vec::new();
    moved(&mut h, centre);
    button(&mut h, centre, true);
    h.step();
    for k in 1..=90 {
        let at = centre + egui::vec2((k as f32 * 2.0).min(120.0), (k as f32).min(60.0));
        moved(&mut h, at);
        pan.push(cpu_frame(&mut h));
    }
    button(&mut h, centre + egui::vec2(120.0, 60.0), false);
    // The pointer still after the pan: the background follows the window (one prediction).
    let mut settle = Vec::new();
    for _ in 0..5 {
        settle.push(cpu_frame(&mut h));
    }
    let mut zoom = Vec::new();
    moved(&mut h, centre);
    for _ in 0..40 {
        h.event(Event::MouseWheel {
            unit: egui::MouseWheelUnit::Point,
            delta: egui::vec2(0.0, 60.0),
            phase: egui::TouchPhase::Move,
            source: egui::MouseWheelSource::Wheel,
            modifiers: Default::default(),
        });
        zoom.push(cpu_frame(&mut h));
    }
    // The smooth scroll runs out over later frames (zoom frames too), then the view settles.
    let (mut same, mut last) = (0, h.state().latent.window(s, true));
    while same < 5 && zoom.len() < 600 {
        zoom.push(cpu_frame(&mut h));
        let now = h.state().latent.window(s, true);
        same = if now == last { same + 1 } else { 0 };
        last = now;
    }
    let mut still = Vec::new();
    for _ in 0..30 {
        still.push(cpu_frame(&mut h));
    }
    if let Some(shot) = args.get(2) {
        // Back to the whole window (double-click), then drawn.
        h.state_mut().latent.reset();
        h.step();
        h.step();
        let image = h.render().expect("a frame");
        image.save(shot).expect("the screenshot");
    }
    let (hover_med, hover_max) = spread(&mut hover);
    let (pan_med, pan_max) = spread(&mut pan);
    let (settle_med, settle_max) = spread(&mut settle);
    let (zoom_med, zoom_max) = spread(&mut zoom);
    let (still_med, still_max) = spread(&mut still);
    println!(
        "{{\"run\":\"{}\",\"stream\":\"{stream}\",\"rows\":{rows},\"loaded_s\":{loaded:.2},\
         \"first_latent_view_s\":{drawn:.2},\"first_view_frame_s\":{first_frame:.2},\
         \"parts\":{{{}}},\"peak_rss_mb\":{:.0},\"hover_ms\":[{hover_med:.2},{hover_max:.2}],\
         \"pan_ms\":[{pan_med:.2},{pan_max:.2}],\"settle_ms\":[{settle_med:.2},{settle_max:.2}],\
         \"zoom_ms\":[{zoom_med:.2},{zoom_max:.2}],\"still_ms\":[{still_med:.2},{still_max:.2}]}}",
        run.display(),
        parts
            .iter()
            .map(|(p, t)| format!("\"{p}\":{t:.2}"))
            .collect::<Vec<_>>()
            .join(","),
        peak_mb()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
