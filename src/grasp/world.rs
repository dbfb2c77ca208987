//! Generating the grasp world: every object, its planned grasps, their streams and task
//! labels, as a [`Dataset`] — the built-in data every command and the app start from.
//!
//! Deterministic: each object draws its grasps from its own generator, seeded by the world
//! seed and the object's index, so the result (and the bytes written) depend only on the
//! configuration, not on the number of threads.

use super::features::{TRUE_STRUCTURE, grasp_features, object_features, stream_specs};
use super::hand::Hand;
use super::objects::{Object, ObjectClass, catalogue};
use super::planner::{Grasp, attempt};
use super::tutor::{Task, label, region, task_distribution};
use crate::dataset::{
    Ceiling, Dataset, DatasetError, FORMAT, Manifest, ObjectEntry, Question, Split, StreamValues,
    VERSION,
};
use crate::fsutil::write_atomic;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Planning attempts allowed per kept grasp before an object gives up.
const ATTEMPTS_PER_GRASP: usize = 50;

/// What to generate.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldConfig {
    pub seed: u64,
    pub models_per_class: usize,
    pub grasps_per_object: usize,
    pub test_fraction: f64,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            seed: 1,
            models_per_class: 8,
            grasps_per_object: 64,
            test_fraction: 0.3,
        }
    }
}

/// One labelled grasp.
#[derive(Clone, Debug)]
pub struct LabelledGrasp {
    pub object: usize,
    pub grasp: Grasp,
    pub task: Task,
}

/// The generated world.
pub struct World {
    pub config: WorldConfig,
    pub objects: Vec<Object>,
    pub grasps: Vec<LabelledGrasp>,
    pub dataset: Dataset,
    /// Planning attempts made in all.
    pub attempts: usize,
}

/// Why a world cannot be generated.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("--models-per-class must be at least 1")]
    NoModels,
    #[error("--grasps-per-object must be at least 1")]
    NoGrasps,
    #[error("--test-fraction {0} is not in [0, 1)")]
    TestFraction(f64),
    #[error("{0}: no grasp found in {1} attempts")]
    Ungraspable(String, usize),
    #[error("cancelled")]
    Cancelled,
}

/// Generates the world; `progress(done, total)` is called as objects finish.
pub fn generate(
    config: &WorldConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<World, WorldError> {
    generate_cancellable(config, progress, &|| false)
}

/// As [`generate`], stopping with [`WorldError::Cancelled`] once `cancelled()` says so (it is
/// asked before every planning attempt, so a cancel lands within one attempt).
pub fn generate_cancellable(
    config: &WorldConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<World, WorldError> {
    if config.models_per_class == 0 {
        return Err(WorldError::NoModels);
    }
    if config.grasps_per_object == 0 {
        return Err(WorldError::NoGrasps);
    }
    if !(0.0..1.0).contains(&config.test_fraction) {
        return Err(WorldError::TestFraction(config.test_fraction));
    }
    let objects = catalogue(config.models_per_class);
    let hand = Hand::default();
    let done = AtomicUsize::new(0);
    let total = objects.len();
    let per_object: Vec<(Vec<(Grasp, Task)>, usize)> = objects
        .par_iter()
        .enumerate()
        .map(|(i, object)| {
            let mut rng = StdRng::seed_from_u64(mix(config.seed, i as u64));
            let mut kept = Vec::with_capacity(config.grasps_per_object);
            let budget = ATTEMPTS_PER_GRASP * config.grasps_per_object;
            let mut tries = 0;
            while kept.len() < config.grasps_per_object && tries < budget {
                if cancelled() {
                    return None;
                }
                tries += 1;
                if let Some(g) = attempt(&hand, object, &mut rng) {
                    let task = label(object, &g, &mut rng);
                    kept.push((g, task));
                }
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            Some((kept, tries))
        })
        .collect::<Option<_>>()
        .ok_or(WorldError::Cancelled)?;
    let mut grasps = Vec::new();
    let mut attempts = 0;
    for (i, (kept, tries)) in per_object.into_iter().enumerate() {
        if kept.is_empty() {
            return Err(WorldError::Ungraspable(objects[i].name.clone(), tries));
        }
        attempts += tries;
        grasps.extend(kept.into_iter().map(|(grasp, task)| LabelledGrasp {
            object: i,
            grasp,
            task,
        }));
    }
    let dataset = assemble(config, &objects, &grasps);
    Ok(World {
        config: config.clone(),
        objects,
        grasps,
        dataset,
        attempts,
    })
}

/// The streams of every grasp as a dataset.
fn assemble(config: &WorldConfig, objects: &[Object], grasps: &[LabelledGrasp]) -> Dataset {
    let classes: Vec<&str> = ObjectClass::ALL.iter().map(|c| c.name()).collect();
    let tasks: Vec<&str> = Task::ALL.iter().map(|t| t.name()).collect();
    let streams = stream_specs(&classes, &tasks);
    let object_features: Vec<_> = objects.par_iter().map(object_features).collect();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); streams.len()];
    let mut obcl = Vec::with_capacity(grasps.len());
    let mut task = Vec::with_capacity(grasps.len());
    for g in grasps {
        let o = &object_features[g.object];
        let a = grasp_features(&g.grasp, o);
        obcl.push(objects[g.object].class as u32);
        task.push(Task::ALL.iter().position(|&t| t == g.task).expect("a task") as u32);
        let rows: [&[f64]; 9] = [
            &o.size,
            &[o.cvex],
            &o.shape,
            &a.upos,
            &a.dir,
            &a.fcfg,
            &a.coc,
            &[a.fvol],
            &a.cont,
        ];
        for (k, row) in rows.iter().enumerate() {
            values[k + 1].extend_from_slice(row);
        }
    }
    let n = grasps.len();
    let mut order: Vec<usize> = (0..n).collect();
    let split_seed = mix(config.seed, 0x0053_504c_4954);
    order.shuffle(&mut StdRng::seed_from_u64(split_seed));
    let mut test = order[..(config.test_fraction * n as f64).round() as usize].to_vec();
    test.sort_unstable();
    let last = streams.len() - 1;
    let values = values
        .into_iter()
        .enumerate()
        .map(|(k, v)| match k {
            0 => StreamValues::Discrete(obcl.clone()),
            k if k == last => StreamValues::Discrete(task.clone()),
            _ => StreamValues::Continuous(v),
        })
        .collect();
    let manifest = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        csv: "grasps.csv".into(),
        streams,
        objects: objects
            .iter()
            .map(|o| ObjectEntry {
                name: o.name.clone(),
                class: o.class.name().into(),
                mesh: Some(format!("meshes/{}.obj", o.name)),
            })
            .collect(),
        object_column: Some("object".into()),
        split: Split {
            seed: split_seed,
            test_fraction: config.test_fraction,
            test,
            draw: false,
        },
        structure: TRUE_STRUCTURE
            .iter()
            .map(|(p, c)| (p.to_string(), c.to_string()))
            .collect(),
        question: Some(Question {
            target: "task".into(),
            evidence_groups: vec!["A".into(), "O".into()],
        }),
        ceiling: Some({
            let (per_task, overall) = tutor_ceiling(objects, grasps);
            Ceiling {
                target: "task".into(),
                accuracy_per_state: per_task.to_vec(),
                accuracy: overall,
            }
        }),
        truth: None,
        notes: format!(
            "latentbn synthetic grasp world: seed {}, {} models per class, {} grasps per object",
            config.seed, config.models_per_class, config.grasps_per_object
        ),
    };
    Dataset {
        manifest,
        index_column: false,
        values,
        row_objects: Some(grasps.iter().map(|g| g.object).collect()),
        rows: n,
        truth: None,
    }
}

impl World {
    /// Writes the dataset and every object's mesh (`meshes/NAME.obj`) into `dir`.
    pub fn save(&self, dir: &Path) -> Result<(), DatasetError> {
        let meshes = dir.join("meshes");
        std::fs::create_dir_all(&meshes).map_err(|source| DatasetError::Write {
            file: meshes.display().to_string(),
            source,
        })?;
        for o in &self.objects {
            let path = meshes.join(format!("{}.obj", o.name));
            write_atomic(&path, o.mesh.to_obj(&o.name).as_bytes()).map_err(|source| {
                DatasetError::Write {
                    file: path.display().to_string(),
                    source,
                }
            })?;
        }
        self.dataset.save(dir)
    }
}

impl World {
    /// The tutor's ceiling on this world's grasps ([`tutor_ceiling`]).
    pub fn tutor_ceiling(&self) -> ([f64; 4], f64) {
        tutor_ceiling(&self.objects, &self.grasps)
    }
}

/// The best any classifier can do against the tutor's noise: predict each grasp's most
/// probable task given its class and region (which the streams only partly reveal). Per
/// task, the share of its grasps this gets right (recall), and overall; on all grasps.
pub fn tutor_ceiling(objects: &[Object], grasps: &[LabelledGrasp]) -> ([f64; 4], f64) {
    let mut right = [0usize; 4];
    let mut total = [0usize; 4];
    for g in grasps {
        let object = &objects[g.object];
        let p = task_distribution(object.class, region(object, &g.grasp));
        let best = (0..4).fold(0, |b, k| if p[k] > p[b] { k } else { b });
        let t = Task::ALL.iter().position(|&x| x == g.task).expect("a task");
        total[t] += 1;
        right[t] += usize::from(best == t);
    }
    let recall = std::array::from_fn(|t| right[t] as f64 / total[t].max(1) as f64);
    let overall = right.iter().sum::<usize>() as f64 / total.iter().sum::<usize>().max(1) as f64;
    (recall, overall)
}

/// SplitMix64 of a seed and a stream index: independent generators per object.
fn mix(seed: u64, index: u64) -> u64 {
    let mut z = seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
