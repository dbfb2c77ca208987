//! A world with known truth end to end: `latentbn streams generate` writes a dataset that
//! `latentbn run --data` reads unchanged, and the report measures the recovery (issue 15); bad
//! flags are one line, exit 2 and no directory.

use crate::common::{bin, generate_refused, ok_json, scratch};

#[test]
fn a_generated_world_runs_end_to_end_and_its_recovery_is_reported() {
    let dir = scratch("synthetic");
    let data = dir.join("data");
    let summary = ok_json(
        &bin()
            .args([
                "streams",
                "generate",
                "--json",
                "--streams",
                "6",
                "--rows",
                "900",
            ])
            .args([
                "--states", "2-4", "--dims", "2-4", "--latent", "1-2", "--seed", "3",
            ])
            .arg("--out")
            .arg(&data)
            .output()
            .unwrap(),
    );
    assert_eq!(summary["streams"], 6);
    assert_eq!(summary["test_rows"], 270);
    for f in ["streams.json", "streams.csv", "truth.csv", "truth.bif"] {
        assert!(data.join(f).is_file(), "{f}");
    }
    // The truth network is an ordinary BIF: `latentbn bn` reads it.
    let q = ok_json(
        &bin()
            .args(["bn", "query", "--json", "--target", "s0", "--bif"])
            .arg(data.join("truth.bif"))
            .output()
            .unwrap(),
    );
    assert!(q["s0"].is_array() || q["s0"].is_object(), "{q}");

    std::fs::write(
        dir.join("run.toml"),
        "[gplvm]\ninducing = 6\niters = 300\n[states]\ncandidates = [2, 3, 4, 5]\n",
    )
    .unwrap();
    let report = ok_json(
        &bin()
            .args(["run", "--json", "--no-figures", "--data"])
            .arg(&data)
            .arg("--out")
            .arg(dir.join("run"))
            .arg("--config")
            .arg(dir.join("run.toml"))
            .output()
            .unwrap(),
    );
    let r = &report["recovery"];
    let streams = r["streams"].as_object().unwrap();
    assert_eq!(streams.len(), 6);
    for (name, s) in streams {
        let ari = s["ari"].as_f64().unwrap();
        assert!((-1.0..=1.0).contains(&ari), "{name}: {s}");
        let k = s["states_true"].as_u64().unwrap();
        assert!((2..=4).contains(&k), "{name}: {s}");
    }
    // Well separated clusters (6 sds apart, 5 % noise): most continuous streams' states are
    // the true ones up to names.
    let good = streams
        .values()
        .filter(|s| s["ari"].as_f64().unwrap() > 0.8)
        .count();
    assert!(good >= 4, "{r}");
    for key in ["skeleton_precision", "skeleton_recall"] {
        assert!(
            (0.0..=1.0).contains(&r[key].as_f64().unwrap()),
            "{key}: {r}"
        );
    }
    assert!(r["shd"].as_u64().is_some());
    let (kl, base) = (
        r["query_kl"].as_f64().unwrap(),
        r["query_kl_baseline"].as_f64().unwrap(),
    );
    assert!(kl >= 0.0 && base >= 0.0 && kl < base, "{r}");
    let md = std::fs::read_to_string(dir.join("run/report.md")).unwrap();
    assert!(md.contains("## Recovery of the true world"), "{md}");
}

#[test]
fn bad_generator_flags_are_one_line_and_leave_nothing() {
    for (flags, needle) in [
        (
            &["--states", "5-3"][..],
            "--states 5-3 is not a range within 2-64",
        ),
        (&["--states", "a-b"][..], "'a-b' is not a range such as 2-8"),
        (&["--rows", "3"][..], "--rows 3 is fewer than 10"),
        (&["--noise=-1"][..], "--noise -1 must be a number ≥ 0"),
        (
            &["--test-fraction", "1"][..],
            "--test-fraction 1 is not in [0, 1)",
        ),
    ] {
        generate_refused(&["streams", "generate"], flags, needle);
    }
}
