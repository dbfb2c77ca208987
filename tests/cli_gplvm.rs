//! End-to-end tests of `latentbn gplvm …` as a user runs it: outputs, and bad input that must end
//! in one clear line on stderr, exit code 2 and no output file.

use crate::common::{bin, fixture, ok_json, refused, scratch_dir};
use std::path::{Path, PathBuf};

/// 40 rows of a noisy circle in 3-D, with a header.
fn circle_csv(dir: &Path) -> PathBuf {
    let mut text = String::from("a,b,c\n");
    for i in 0..40 {
        let t = i as f64 * 0.157;
        let e = ((i * 37 % 11) as f64 - 5.0) * 0.01;
        text += &format!(
            "{},{},{}\n",
            t.cos() + e,
            t.sin() - e,
            0.5 * (2.0 * t).cos()
        );
    }
    let path = dir.join("circle.csv");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn fit_then_assign_then_bound_round_trip() {
    let dir = scratch_dir("fit");
    let csv = circle_csv(&dir);
    let model = dir.join("model.json");
    let fit = |out: &Path| {
        bin()
            .args(["gplvm", "fit", "--csv"])
            .arg(&csv)
            .args([
                "--latent",
                "2",
                "--inducing",
                "6",
                "--iters",
                "150",
                "--seed",
                "3",
                "--json",
                "--out",
            ])
            .arg(out)
            .output()
            .unwrap()
    };
    let v = ok_json(&fit(&model));
    for key in [
        "elbo",
        "log_prior",
        "n",
        "d",
        "q",
        "m",
        "iters",
        "seconds",
        "states_used",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!((v["n"].as_u64(), v["d"].as_u64()), (Some(40), Some(3)));
    let states_used = v["states_used"].as_u64().unwrap();
    assert!((1..=6).contains(&states_used));
    assert!(v["log_prior"].as_f64().unwrap() <= 0.0);

    // The same seed gives the same fit, to the last bit.
    assert_eq!(ok_json(&fit(&dir.join("again.json")))["elbo"], v["elbo"]);

    let out = bin()
        .args(["gplvm", "assign", "--json", "--model"])
        .arg(&model)
        .output()
        .unwrap();
    let a = ok_json(&out);
    let hard = a["hard"].as_array().unwrap();
    assert_eq!(hard.len(), 40);
    assert_eq!(a["states_used"].as_u64(), Some(states_used));
    for row in a["soft"].as_array().unwrap() {
        let s: f64 = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum();
        assert!((s - 1.0).abs() < 1e-9);
    }

    // New rows: the training rows themselves land (mostly) in their own states.
    let out = bin()
        .args(["gplvm", "assign", "--json", "--model"])
        .arg(&model)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    let b = ok_json(&out);
    let same = b["hard"]
        .as_array()
        .unwrap()
        .iter()
        .zip(hard)
        .filter(|(x, y)| x == y)
        .count();
    assert!(
        same >= 36,
        "only {same} of 40 training rows kept their state"
    );

    // One changed digit in the file is refused.
    let text = std::fs::read_to_string(&model).unwrap();
    let pos = text.find("\"noise_variance\":").unwrap() + "\"noise_variance\":".len() + 2;
    let mut bytes = text.clone().into_bytes();
    bytes[pos] = if bytes[pos] == b'7' { b'3' } else { b'7' };
    let corrupt = dir.join("corrupt.json");
    std::fs::write(&corrupt, &bytes).unwrap();
    let out = bin()
        .args(["gplvm", "assign", "--model"])
        .arg(&corrupt)
        .output()
        .unwrap();
    refused(&out, "checksum mismatch");

    // The model file is a parameter file: `bound` on the standardised data gives the fit's ELBO.
    let text = std::fs::read_to_string(&model).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut std_csv = String::from("a,b,c\n");
    for row in m["y"].as_array().unwrap() {
        let cells: Vec<String> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| format!("{}", x.as_f64().unwrap()))
            .collect();
        std_csv += &(cells.join(",") + "\n");
    }
    let ycsv = dir.join("standardised.csv");
    std::fs::write(&ycsv, std_csv).unwrap();
    let out = bin()
        .args(["gplvm", "bound", "--json", "--csv"])
        .arg(&ycsv)
        .arg("--params")
        .arg(&model)
        .output()
        .unwrap();
    let e = ok_json(&out)["elbo"].as_f64().unwrap();
    let f = v["elbo"].as_f64().unwrap();
    assert!((e - f).abs() < 1e-9 * f.abs(), "bound {e} vs fit {f}");
}

#[test]
fn bound_equals_gpy_on_a_fixture() {
    let dir = scratch_dir("bound");
    let case: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("gplvm/case_wide.json")).unwrap())
            .unwrap();
    let mut csv = String::new();
    for row in case["y"].as_array().unwrap() {
        let cells: Vec<String> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| format!("{:e}", x.as_f64().unwrap()))
            .collect();
        csv += &(cells.join(" ") + "\n");
    }
    let data = dir.join("y.txt");
    std::fs::write(&data, csv).unwrap();
    let params = dir.join("params.json");
    std::fs::write(&params, case["params"].to_string()).unwrap();
    let out = bin()
        .args(["gplvm", "bound", "--gpy-jitter", "--json", "--csv"])
        .arg(&data)
        .arg("--params")
        .arg(&params)
        .output()
        .unwrap();
    let ours = ok_json(&out)["elbo"].as_f64().unwrap();
    let gpy = case["elbo"].as_f64().unwrap();
    assert!(
        (ours - gpy).abs() < 1e-6 * gpy.abs(),
        "ours {ours} GPy {gpy}"
    );
}

/// Runs `fit` on `csv_text` with extra flags and expects failure: exit 2, one stderr line that
/// contains `needle`, and no model file.
fn fit_fails(name: &str, csv_text: &str, flags: &[&str], needle: &str) {
    let dir = scratch_dir(name);
    let csv = dir.join("data.csv");
    std::fs::write(&csv, csv_text).unwrap();
    let model = dir.join("model.json");
    let out = bin()
        .args(["gplvm", "fit", "--csv"])
        .arg(&csv)
        .args(flags)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    refused(&out, needle);
    assert!(!model.exists(), "{name}: a model file was left behind");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "{name}: stray files {left:?}");
}

#[test]
fn bad_input_is_one_line_exit_2_and_no_output() {
    let good = "a,b\n1,2\n2,1\n3,5\n4,4\n";
    fit_fails(
        "nan",
        "a,b\n1,2\nNaN,3\n",
        &[],
        "data.csv:3: column 'a': NaN is not a finite number",
    );
    fit_fails(
        "inf",
        "a,b\n1,2\n3,-inf\n",
        &[],
        "data.csv:3: column 'b': -inf is not a finite number",
    );
    fit_fails(
        "ragged",
        "a,b\n1,2\n3\n",
        &[],
        "data.csv:3: 1 values where the header has 2",
    );
    fit_fails(
        "text",
        "a,b\n1,2\n3,four\n",
        &[],
        "data.csv:3: column 'b': 'four' is not a number",
    );
    fit_fails("empty", "", &[], "data.csv: no data rows");
    fit_fails("header-only", "a,b\n", &[], "data.csv: no data rows");
    fit_fails(
        "few-rows",
        good,
        &["--inducing", "10"],
        "10 inducing points need at least 10 data rows, but there are 4",
    );
    fit_fails(
        "constant",
        "a,b\n1,2\n1,2\n1,2\n",
        &["--inducing", "2"],
        "every column is constant on the training rows (the first, 'a', is 1)",
    );
    fit_fails(
        "q0",
        good,
        &["--latent", "0", "--inducing", "2"],
        "latent dimension Q must be at least 1",
    );
    fit_fails(
        "m0",
        good,
        &["--inducing", "0"],
        "number of inducing points M must be at least 1",
    );
    fit_fails(
        "width",
        good,
        &["--inducing", "2", "--prior-width", "0"],
        "--prior-width 0",
    );
    fit_fails(
        "beta",
        good,
        &["--inducing", "2", "--prior-beta", "NaN"],
        "--prior-beta NaN",
    );
    fit_fails(
        "flag",
        good,
        &["--inducing", "many"],
        "invalid value 'many'",
    );
}

#[test]
fn missing_files_and_bad_model_files_are_clear_errors() {
    let dir = scratch_dir("files");
    let run = |args: &[&str], needle: &str| {
        refused(&bin().args(args).output().unwrap(), needle);
    };
    let missing = dir.join("nope.csv");
    run(
        &[
            "gplvm",
            "fit",
            "--csv",
            missing.to_str().unwrap(),
            "--out",
            "x.json",
        ],
        "nope.csv: cannot read",
    );

    let truncated = dir.join("truncated.json");
    std::fs::write(
        &truncated,
        r#"{"format": "latentbn-gplvm", "version": 1, "columns": ["#,
    )
    .unwrap();
    run(
        &["gplvm", "assign", "--model", truncated.to_str().unwrap()],
        "truncated.json: not a latentbn GP-LVM model file",
    );

    let future = dir.join("future.json");
    std::fs::write(&future, r#"{"format": "latentbn-gplvm", "version": 99}"#).unwrap();
    run(
        &["gplvm", "assign", "--model", future.to_str().unwrap()],
        "model file version 99, but this build reads version 1",
    );

    let foreign = dir.join("foreign.json");
    std::fs::write(&foreign, r#"{"hello": 1}"#).unwrap();
    run(
        &["gplvm", "assign", "--model", foreign.to_str().unwrap()],
        "format '(missing)'",
    );

    let params = dir.join("p.json");
    std::fs::write(
        &params,
        r#"{"x_mean": [[0.0]], "x_var": [[-1.0]], "z": [[0.0]], "kernel_variance": 1.0, "lengthscales": [1.0], "noise_variance": 1.0}"#,
    )
    .unwrap();
    let data = dir.join("y.csv");
    std::fs::write(&data, "a\n1\n").unwrap();
    run(
        &[
            "gplvm",
            "bound",
            "--csv",
            data.to_str().unwrap(),
            "--params",
            params.to_str().unwrap(),
        ],
        "x_var[0][0] is -1; variances must be > 0",
    );
}
