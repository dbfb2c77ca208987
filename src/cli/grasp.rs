//! `latentbn grasp …`: the synthetic grasp world.

use super::{Progress, print_json};
use clap::{Args, Subcommand};
use latentbn::dataset::StreamValues;
use latentbn::grasp::tutor::Task;
use latentbn::grasp::{WorldConfig, generate};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub enum GraspCommand {
    /// Generate the grasp world (objects, grasps, streams, task labels) as a dataset directory.
    Generate(GenerateArgs),
}

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// Directory for streams.json, grasps.csv and meshes/*.obj (created).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Seed of the grasps, labels and split (not of the object models).
    #[arg(long, value_name = "S", default_value_t = WorldConfig::default().seed)]
    seed: u64,
    /// Models per object class (6 classes).
    #[arg(long, value_name = "N", default_value_t = WorldConfig::default().models_per_class)]
    models_per_class: usize,
    /// Grasps kept per object.
    #[arg(long, value_name = "G", default_value_t = WorldConfig::default().grasps_per_object)]
    grasps_per_object: usize,
    /// Fraction of the grasps held out as the test split.
    #[arg(long, value_name = "F", default_value_t = WorldConfig::default().test_fraction)]
    test_fraction: f64,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(command: GraspCommand) -> anyhow::Result<()> {
    match command {
        GraspCommand::Generate(a) => generate_cmd(a),
    }
}

fn generate_cmd(a: GenerateArgs) -> anyhow::Result<()> {
    let config = WorldConfig {
        seed: a.seed,
        models_per_class: a.models_per_class,
        grasps_per_object: a.grasps_per_object,
        test_fraction: a.test_fraction,
    };
    let started = Instant::now();
    let bar = Progress::new("objects", (6 * config.models_per_class) as u64, a.json);
    let world = generate(&config, &|done, _| bar.set_position(done as u64))?;
    bar.finish();
    world.save(&a.out)?;
    let seconds = started.elapsed().as_secs_f64();
    let d = &world.dataset;
    let task = d.stream("task").expect("a task stream");
    let StreamValues::Discrete(labels) = &d.values[task] else {
        unreachable!("task is discrete")
    };
    let mut counts = [0usize; 4];
    for &t in labels {
        counts[t as usize] += 1;
    }
    let (ceiling, ceiling_all) = world.tutor_ceiling();
    if a.json {
        print_json(&json!({
            "tutor_ceiling": {
                "accuracy_per_task": ceiling,
                "accuracy": ceiling_all,
            },
            "out": a.out.display().to_string(),
            "rows": d.rows,
            "objects": world.objects.len(),
            "attempts": world.attempts,
            "test_rows": d.manifest.split.test.len(),
            "tasks": Task::ALL.iter().zip(counts).map(|(t, c)| (t.name().to_string(), json!(c))).collect::<serde_json::Map<_, _>>(),
            "seconds": seconds,
        }));
    } else {
        println!(
            "{} grasps of {} objects ({} attempts, {} held out) in {seconds:.2} s -> {}",
            d.rows,
            world.objects.len(),
            world.attempts,
            d.manifest.split.test.len(),
            a.out.display()
        );
        let tasks: Vec<String> = Task::ALL
            .iter()
            .zip(counts)
            .map(|(t, c)| format!("{} {c}", t.name()))
            .collect();
        println!("tasks: {}", tasks.join(", "));
        let best: Vec<String> = Task::ALL
            .iter()
            .zip(ceiling)
            .map(|(t, c)| format!("{} {:.0} %", t.name(), 100.0 * c))
            .collect();
        println!(
            "tutor ceiling (most probable task of each grasp's region): {}, overall {:.0} %",
            best.join(", "),
            100.0 * ceiling_all
        );
    }
    Ok(())
}
