//! A soak of the explorer, driven headless by egui_kittest: `RETRAINS` retrains of one stream
//! (M cycling through 4…8) and, every fifth, a reopening of the kept run in a new explorer;
//! after each, the process's resident memory and thread count. Each retrain's run must equal
//! the library's own warm retrain from the same run with the same configuration (the app adds
//! nothing and loses nothing), and each reopened run the one it reopens.
//!
//!     cargo run --release --example app_soak -- [RETRAINS]
//!
//! Prints one JSON line per step, then a summary line. The world is small (12 objects, 30
//! grasps each), so that the soak measures the explorer rather than the fits.

use egui_kittest::Harness;
use latentbn::app::{Explorer, Settings, Source, Status};
use latentbn::grasp::WorldConfig;
use latentbn::pipeline::{PipelineConfig, Refit, retrain_stream};
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

const CONFIG: &str = "seed = 1\n[gplvm]\ninducing = 6\niters = 300\n[states]\ncandidates = [2, 3, 4]\ncount = 3\n[evaluate]\nsamples = 60\nsphere_points = 64\n";
const STREAM: &str = "fcfg";

fn harness(e: Explorer) -> Harness<'static, Explorer> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, e: &mut Explorer| e.ui(ui), e)
}

fn settle(h: &mut Harness<'_, Explorer>) {
    let start = Instant::now();
    while h.state().working() {
        assert!(
            start.elapsed() < Duration::from_secs(600),
            "a job did not end"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    if let Status::Failed(m) = &h.state().status {
        panic!("a job failed: {m}");
    }
    h.run();
}

/// Resident memory (MB) and threads of this process.
fn usage() -> (f64, usize) {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    let threads = std::fs::read_dir("/proc/self/task").map_or(0, |d| d.count());
    (pages * 4096.0 / 1e6, threads)
}

fn main() {
    let retrains: usize = std::env::args()
        .nth(1)
        .map_or(50, |n| n.parse().expect("RETRAINS"));
    let dir = std::env::temp_dir().join(format!("latentbn-soak-{}", std::process::id()));
    let settings = Settings {
        source: Source::World(WorldConfig {
            models_per_class: 2,
            grasps_per_object: 30,
            ..WorldConfig::default()
        }),
        config: toml::from_str::<PipelineConfig>(CONFIG).expect("config"),
        workdir: dir.join("world"),
        ..Settings::default()
    };
    let mut h = harness(Explorer::new(settings));
    settle(&mut h);
    let (mb0, threads0) = usage();
    println!("{{\"step\": \"trained\", \"rss_mb\": {mb0:.1}, \"threads\": {threads0}}}");
    let (mut reopened, mut peak) = (0, mb0);
    let go = |_: latentbn::pipeline::Event<'_>| ControlFlow::Continue(());
    for i in 0..retrains {
        let m = 4 + i % 5;
        let before = h.state().trained.clone().expect("a run");
        h.state_mut()
            .settings
            .config
            .stream_overrides_mut(STREAM)
            .inducing = Some(m);
        let config = h.state().settings.config.clone();
        h.state_mut().retrain_stream(STREAM);
        settle(&mut h);
        let got = h.state().trained.clone().expect("a run");
        let want = retrain_stream(
            &before.data,
            &config,
            &before.model,
            STREAM,
            Refit::Warm,
            &go,
        )
        .expect("the library's retrain");
        let s = want.stream(STREAM).expect("a stream");
        let same = got.model.models[s].as_ref().map(|x| &x.gplvm.params)
            == want.models[s].as_ref().map(|x| &x.gplvm.params)
            && got.model.network.parents == want.network.parents
            && got.model.network.cpts == want.network.cpts;
        assert!(same, "retrain {i}: the explorer's run is not the library's");
        if i % 5 == 4 {
            let settings = h.state().settings.clone();
            assert!(h.state_mut().shutdown(Duration::from_secs(10)));
            drop(h);
            h = harness(Explorer::resume(settings));
            settle(&mut h);
            let again = h.state().trained.clone().expect("a run");
            assert_eq!(
                again.states.columns, got.states.columns,
                "reopening {reopened}"
            );
            reopened += 1;
        }
        let (mb, threads) = usage();
        peak = peak.max(mb);
        println!(
            "{{\"step\": {}, \"m\": {m}, \"reopened\": {reopened}, \"rss_mb\": {mb:.1}, \"threads\": {threads}}}",
            i + 1
        );
    }
    assert!(h.state_mut().shutdown(Duration::from_secs(10)));
    drop(h);
    std::thread::sleep(Duration::from_millis(200));
    let (mb, threads) = usage();
    println!(
        "{{\"retrains\": {retrains}, \"reopenings\": {reopened}, \"rss_mb_after_training\": {mb0:.1}, \"rss_mb_peak\": {peak:.1}, \"rss_mb_end\": {mb:.1}, \"threads_after_training\": {threads0}, \"threads_end\": {threads}, \"every_run_equal_to_the_library\": true}}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
