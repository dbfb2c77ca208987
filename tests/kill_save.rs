//! A save killed at any moment leaves either no model file or a complete, valid one (issue 8):
//! files are written to a temporary file and renamed.

use crate::common::bin;
use std::process::Stdio;
use std::time::Instant;

#[test]
fn killing_a_fit_mid_save_never_leaves_a_broken_model() {
    let dir = std::env::temp_dir().join(format!("latentbn-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // 40 000 rows make the model file ~10 MB, so saving takes a good part of the run.
    let mut text = String::from("a,b,c,d\n");
    for i in 0..40_000 {
        let t = i as f64 * 0.001;
        text += &format!(
            "{},{},{},{}\n",
            t.sin(),
            t.cos(),
            (2.0 * t).sin(),
            (i % 7) as f64
        );
    }
    let csv = dir.join("big.csv");
    std::fs::write(&csv, text).unwrap();
    let model = dir.join("model.json");
    let run = || {
        bin()
            .args([
                "gplvm",
                "fit",
                "--latent",
                "2",
                "--inducing",
                "4",
                "--iters",
                "0",
                "--no-prior",
                "--csv",
            ])
            .arg(&csv)
            .arg("--out")
            .arg(&model)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    // How long a whole run takes, to spread the kills over it.
    let start = Instant::now();
    assert!(run().wait().unwrap().success());
    let full = start.elapsed();
    let mut outcomes = (0, 0);
    let mut check = |model: &std::path::Path| {
        if model.exists() {
            latentbn::gplvm::GplvmModel::load(model).expect("a model file that exists is complete");
            outcomes.1 += 1;
        } else {
            outcomes.0 += 1;
        }
    };
    // Kills at spread-out moments of the run …
    for k in 0..8u32 {
        let _ = std::fs::remove_file(&model);
        let mut child = run();
        std::thread::sleep(full.mul_f64(0.3 + 0.1 * k as f64));
        let _ = child.kill();
        let _ = child.wait();
        check(&model);
    }
    // … and the instant the model path appears: a writer that is not atomic would be caught
    // mid-write here.
    for _ in 0..4 {
        let _ = std::fs::remove_file(&model);
        let mut child = run();
        while !model.exists() && child.try_wait().unwrap().is_none() {
            std::thread::sleep(std::time::Duration::from_micros(50));
        }
        let _ = child.kill();
        let _ = child.wait();
        check(&model);
    }
    eprintln!(
        "killed 12 runs of {full:?}: {} left no file, {} a complete one",
        outcomes.0, outcomes.1
    );
    // A leftover temporary file is allowed (the kill gives no chance to remove it); the model
    // path itself is only ever the complete file.
    let _ = std::fs::remove_dir_all(&dir);
}
