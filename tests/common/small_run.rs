//! A small trained run shared by the pipeline and figure tests: a 12-object grasp world, short
//! GP-LVM fits, two automatic-M candidates, three candidate numbers of states (seconds in all).

use latentbn::dataset::Dataset;
use latentbn::grasp::{WorldConfig, generate};
use latentbn::pipeline::{Evaluation, PipelineConfig, PipelineModel, evaluate, train};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

pub const SMALL: &str = "seed = 1\n[gplvm]\ninducing = 5\niters = 300\n[auto_m]\nenabled = true\ncandidates = [3, 5]\niters = 60\n[states]\ncandidates = [2, 3, 4]\ncount = 3\n[evaluate]\nsamples = 60\nsphere_points = 64\n";

/// The small world, saved in `dir` and loaded back.
pub fn small_world(dir: &Path) -> Dataset {
    let config = WorldConfig {
        models_per_class: 2,
        grasps_per_object: 30,
        ..WorldConfig::default()
    };
    generate(&config, &|_, _| {}).unwrap().save(dir).unwrap();
    Dataset::load(dir).unwrap()
}

/// The small configuration written to `dir/small.toml`.
pub fn small_config(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("small.toml");
    std::fs::write(&path, SMALL).unwrap();
    path
}

/// A trained and evaluated small run; its data in `dir/data`.
pub fn small_run(dir: &Path) -> (Dataset, PipelineModel, Evaluation) {
    let data = small_world(&dir.join("data"));
    let config = PipelineConfig::load(&small_config(dir)).unwrap();
    let model = train(&data, &config, &|_| ControlFlow::Continue(())).unwrap();
    let evaluation = evaluate(&model, &data).unwrap();
    (data, model, evaluation)
}
