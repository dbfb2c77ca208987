//! The explorer driven headless by egui_kittest: it starts training at once, keeps drawing
//! frames while the worker trains, shows the result; cancel stops the worker within a second.

mod support;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use latentbn::app::{Explorer, Status};
use latentbn::grasp::WorldConfig;
use latentbn::pipeline::PipelineConfig;
use std::time::{Duration, Instant};

fn small() -> (WorldConfig, PipelineConfig) {
    let world = WorldConfig {
        models_per_class: 2,
        grasps_per_object: 30,
        ..WorldConfig::default()
    };
    let config: PipelineConfig = toml::from_str(support::SMALL).unwrap();
    (world, config)
}

#[test]
fn trains_in_the_background_while_frames_keep_coming_and_cancel_stops_it() {
    let (world, config) = small();
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1100.0, 700.0))
        .build_ui_state(
            |ui, e: &mut Explorer| e.ui(ui),
            Explorer::new(world, config),
        );
    let start = Instant::now();
    let mut frames_while_training = 0;
    while harness.state().training() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "training did not finish"
        );
        harness.step();
        frames_while_training += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        matches!(harness.state().status, Status::Ready),
        "training failed"
    );
    assert!(
        frames_while_training > 10,
        "only {frames_while_training} frames while training"
    );
    harness.run();
    harness.get_by_label("Retrain").click();
    harness.step();
    assert!(harness.state().training());
    harness.step();
    harness.get_by_label("Cancel").click();
    let t = Instant::now();
    while harness.state().training() {
        assert!(
            t.elapsed() < Duration::from_secs(1),
            "cancel took more than a second"
        );
        harness.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(matches!(harness.state().status, Status::Cancelled));
}
