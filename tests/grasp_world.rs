//! The built-in grasp world at its default size: deterministic bytes, physically sound grasps,
//! labels within the affordances, streams of the documented dimensions, a directory that
//! loads back to the same dataset — and the `grasp generate` command.

use crate::common::{bin, generate_refused, scratch};
use latentbn::dataset::{Dataset, StreamValues};
use latentbn::grasp::hand::Hand;
use latentbn::grasp::planner::{CONTACT_DISTANCE, clearance};
use latentbn::grasp::tutor::{Task, affords};
use latentbn::grasp::{WorldConfig, generate};
use std::path::Path;

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for sub in ["", "meshes"] {
        let mut entries: Vec<_> = std::fs::read_dir(dir.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        entries.sort();
        for p in entries {
            out.push((
                p.strip_prefix(dir).unwrap().display().to_string(),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    out
}

#[test]
fn the_default_world_is_sound_deterministic_and_round_trips() {
    let config = WorldConfig::default();
    let world = generate(&config, &|_, _| {}).unwrap();
    let d = &world.dataset;
    assert_eq!(world.objects.len(), 48);
    assert_eq!(
        d.rows,
        48 * config.grasps_per_object,
        "every object keeps its grasps"
    );

    // Physically sound: ≥ 2 contacts, none further than the contact distance, no link inside
    // the object beyond 0.1 mm, joints within their limits.
    let hand = Hand::default();
    for g in &world.grasps {
        let object = &world.objects[g.object];
        assert!(
            g.grasp.contacts.len() >= 2,
            "{}: {} contacts",
            object.name,
            g.grasp.contacts.len()
        );
        assert!(
            g.grasp
                .contacts
                .iter()
                .all(|c| c.distance < CONTACT_DISTANCE)
        );
        let gap = clearance(&hand, object, &g.grasp.pose, &g.grasp.joints);
        assert!(gap > -1e-4, "{}: interpenetration {gap} m", object.name);
        assert!(hand.within_limits(&g.grasp.joints));
    }

    // Labels within the affordances, and the paper's exclusions in particular.
    let obcl = d.stream("obcl").unwrap();
    let task = d.stream("task").unwrap();
    let (StreamValues::Discrete(classes), StreamValues::Discrete(tasks)) =
        (&d.values[obcl], &d.values[task])
    else {
        panic!("obcl and task are discrete")
    };
    let mut seen = std::collections::HashSet::new();
    for (g, (&c, &t)) in world.grasps.iter().zip(classes.iter().zip(tasks)) {
        let class = world.objects[g.object].class;
        assert_eq!(c, class as u32);
        assert_eq!(Task::ALL[t as usize], g.task);
        assert!(affords(class, g.task), "{class:?} labelled {:?}", g.task);
        seen.insert((class.name(), g.task.name()));
    }
    for forbidden in [
        ("glass", "tool-use"),
        ("hammer", "pouring"),
        ("hammer", "dish-washing"),
        ("screwdriver", "pouring"),
        ("screwdriver", "dish-washing"),
    ] {
        assert!(!seen.contains(&forbidden), "{forbidden:?}");
    }
    for t in Task::ALL {
        assert!(seen.iter().any(|s| s.1 == t.name()), "no {t:?} at all");
    }

    // The tutor is as consistent as the paper's (Table I): knowing each grasp's region, ≥ 85 %
    // of pouring, tool-use and dish-washing are the region's most probable task, and hand-over
    // is the confusable one. The ceiling travels with the data.
    let (ceiling, _) = world.tutor_ceiling();
    for t in [Task::Pouring, Task::ToolUse, Task::DishWashing] {
        assert!(ceiling[t as usize] >= 0.85, "{t:?}: {ceiling:?}");
    }
    assert!(
        ceiling[1..].iter().all(|&c| c > ceiling[0]),
        "hand-over is the most confused: {ceiling:?}"
    );
    let written = d.manifest.ceiling.as_ref().expect("the ceiling");
    assert_eq!(
        (written.target.as_str(), &written.accuracy_per_state[..]),
        ("task", &ceiling[..])
    );

    // Streams of the documented dimensions, all finite.
    let dims: Vec<(&str, usize)> = d
        .manifest
        .streams
        .iter()
        .map(|s| (s.name.as_str(), s.columns.len()))
        .collect();
    let expected = [
        ("obcl", 1),
        ("size", 3),
        ("cvex", 1),
        ("shape", 3),
        ("upos", 3),
        ("dir", 9),
        ("fcfg", 20),
        ("coc", 3),
        ("fvol", 1),
        ("cont", 2),
        ("task", 1),
    ];
    assert_eq!(dims, expected);
    for (s, v) in d.manifest.streams.iter().zip(&d.values) {
        match v {
            StreamValues::Continuous(x) => {
                assert_eq!(x.len(), d.rows * s.columns.len(), "{}", s.name);
                assert!(x.iter().all(|v| v.is_finite()), "{}", s.name);
            }
            StreamValues::Discrete(x) => assert_eq!(x.len(), d.rows),
        }
    }
    // dir is a rotation matrix, row by row: orthonormal rows, determinant +1.
    let StreamValues::Continuous(r) = &d.values[d.stream("dir").unwrap()] else {
        unreachable!()
    };
    for m in r.chunks(9) {
        let row = |i: usize| [m[3 * i], m[3 * i + 1], m[3 * i + 2]];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for i in 0..3 {
            for j in 0..3 {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((dot(row(i), row(j)) - want).abs() < 1e-9, "{m:?}");
            }
        }
        let [x, y, z] = [row(0), row(1), row(2)];
        let cross = [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ];
        assert!((dot(cross, z) - 1.0).abs() < 1e-9, "{m:?}");
    }
    let held_out = d.manifest.split.test.len() as f64 / d.rows as f64;
    assert!((held_out - config.test_fraction).abs() < 1e-3);

    // Saved and loaded back: the same dataset; generated again: the same bytes.
    let (a, b) = (scratch("world-a"), scratch("world-b"));
    world.save(&a).unwrap();
    assert_eq!(&Dataset::load(&a).unwrap(), d);
    generate(&config, &|_, _| {}).unwrap().save(&b).unwrap();
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.len(), 2 + 48);
    for ((na, ba), (nb, bb)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between two runs with the same seed");
    }
    let other = generate(&WorldConfig { seed: 2, ..config }, &|_, _| {}).unwrap();
    assert_ne!(other.dataset.to_csv(), d.to_csv());
    for dir in [a, b] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn grasp_generate_writes_a_loadable_directory_and_rejects_bad_flags() {
    let out = scratch("world-cli");
    let run = bin()
        .args(["grasp", "generate", "--out"])
        .arg(&out)
        .args([
            "--models-per-class",
            "2",
            "--grasps-per-object",
            "8",
            "--seed",
            "7",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["rows"], 96);
    assert_eq!(v["objects"], 12);
    let total: u64 = v["tasks"]
        .as_object()
        .unwrap()
        .values()
        .map(|c| c.as_u64().unwrap())
        .sum();
    assert_eq!(total, 96);
    // With --json the progress is JSON lines on stderr: the stage's start, then its end with
    // every object done.
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&run.stderr)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect();
    assert!(lines.len() >= 2, "{lines:?}");
    assert!(
        lines
            .iter()
            .all(|l| l["stage"] == "objects" && l["total"] == 12)
    );
    assert_eq!(lines[0]["done"], 0);
    let last = lines.last().unwrap();
    assert_eq!(last["done"], 12);
    assert_eq!(last["eta_s"], 0.0);
    assert!(last["elapsed_s"].as_f64().unwrap() >= 0.0);
    let d = Dataset::load(&out).unwrap();
    assert_eq!(d.rows, 96);
    assert!(out.join("meshes/mug_1.obj").is_file());
    std::fs::remove_dir_all(&out).unwrap();

    for (flags, needle) in [
        (
            &["--models-per-class", "0"][..],
            "--models-per-class must be at least 1",
        ),
        (
            &["--grasps-per-object", "0"][..],
            "--grasps-per-object must be at least 1",
        ),
        (
            &["--test-fraction", "1.5"][..],
            "--test-fraction 1.5 is not in [0, 1)",
        ),
        (&["--seed", "x"][..], "invalid value 'x'"),
    ] {
        generate_refused(&["grasp", "generate"], flags, needle);
    }
}
