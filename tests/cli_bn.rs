//! End-to-end tests of `latentbn bn …`: scores, learning, queries (single and batch), SHD, and
//! bad input that must end in one line on stderr, exit code 2 and no output file.

use crate::common::{bin, fixture, ok_json, refused, scratch_dir};
use std::path::{Path, PathBuf};

/// `bn score --score SCORE --json` of `bif` on the asia sample.
fn asia_score(score: &str, bif: &Path) -> f64 {
    let out = bin()
        .args(["bn", "score", "--score", score, "--json", "--csv"])
        .arg(fixture("bn/asia_sample.csv"))
        .arg("--bif")
        .arg(bif)
        .output()
        .unwrap();
    ok_json(&out)["score"].as_f64().unwrap()
}

/// `bn learn --score SCORE --json` on the asia sample, written to `out`.
fn asia_learn(score: &str, out: &Path) -> serde_json::Value {
    let run = bin()
        .args(["bn", "learn", "--score", score, "--json", "--csv"])
        .arg(fixture("bn/asia_sample.csv"))
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    ok_json(&run)
}

#[test]
fn score_matches_pgmpy_and_learn_query_shd_work() {
    let dir = scratch_dir("bn-flow");
    let fx: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("bn/asia_scores.json")).unwrap())
            .unwrap();
    let ours = asia_score("bic", &fixture("bif/asia.bif.gz"));
    let theirs = fx["dags"]["true"]["scores"]["bic"].as_f64().unwrap();
    assert!((ours - theirs).abs() < 1e-9 * theirs.abs());

    let learned = dir.join("asia.bif");
    let v = asia_learn("bic", &learned);
    assert!(v["edges"].as_array().unwrap().len() >= 4);
    assert!(v["seconds"].as_f64().unwrap() >= 0.0);
    // The reported score is the score of the network written (greedy search may stop below
    // the true DAG's: on this sample it does, −4486.9 against −4481.0).
    let rescored = asia_score("bic", &learned);
    assert!((rescored - v["score"].as_f64().unwrap()).abs() < 1e-9 * rescored.abs());

    let out = bin()
        .args(["bn", "shd", "--json", "--bif"])
        .arg(&learned)
        .arg("--bif")
        .arg(fixture("bif/asia.bif.gz"))
        .output()
        .unwrap();
    let d = ok_json(&out)["shd"].as_u64().unwrap();
    assert!(d <= 12, "SHD {d}");

    let out = bin()
        .args([
            "bn",
            "query",
            "--json",
            "--target",
            "lung,bronc",
            "--evidence",
            "smoke=yes,xray=yes",
            "--bif",
        ])
        .arg(fixture("bif/asia.bif.gz"))
        .output()
        .unwrap();
    let a = ok_json(&out);
    let s: f64 = a["lung"]
        .as_object()
        .unwrap()
        .values()
        .map(|p| p.as_f64().unwrap())
        .sum();
    assert!((s - 1.0).abs() < 1e-12);
    assert!(a["lung"]["yes"].as_f64().unwrap() > 0.1);

    let batch = dir.join("q.jsonl");
    std::fs::write(
        &batch,
        "{\"evidence\": {\"smoke\": \"yes\", \"xray\": \"yes\"}, \"targets\": [\"lung\", \"bronc\"]}\n\
         {\"evidence\": {}, \"targets\": [\"dysp\"], \"soft\": {\"asia\": [0.9, 0.1]}}\n\
         {\"targets\": [\"tub\"], \"marginal\": {\"either\": [0.5, 0.5]}}\n",
    )
    .unwrap();
    let out = bin()
        .args(["bn", "query", "--queries"])
        .arg(&batch)
        .arg("--bif")
        .arg(fixture("bif/asia.bif.gz"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0], a, "batch answer equals the single query");
}

#[test]
fn most_probable_state_evidence_probability_and_soft_learning() {
    let asia = fixture("bif/asia.bif.gz");
    let out = bin()
        .args([
            "bn",
            "query",
            "--target",
            "lung,bronc",
            "--evidence",
            "smoke=yes",
            "--most-probable",
            "--bif",
        ])
        .arg(&asia)
        .output()
        .unwrap();
    let v = ok_json(&out);
    // p(lung | smoke=yes) = (0.1, 0.9), p(bronc | smoke=yes) = (0.6, 0.4), independent given smoke.
    assert_eq!(
        v["most_probable"],
        serde_json::json!({"lung": "no", "bronc": "yes"})
    );
    assert!((v["probability"].as_f64().unwrap() - 0.54).abs() < 1e-12);
    let out = bin()
        .args([
            "bn",
            "query",
            "--evidence",
            "smoke=yes",
            "--evidence-probability",
            "--bif",
        ])
        .arg(&asia)
        .output()
        .unwrap();
    assert!((ok_json(&out)["p_evidence"].as_f64().unwrap() - 0.5).abs() < 1e-12);

    let dir = scratch_dir("bn-soft");
    let csv = dir.join("soft.csv");
    std::fs::write(
        &csv,
        "a,b\n0,x\n0,~x=0.9|y=0.1\n1,~y=0.8|x=0.2\n1,y\n0,x\n1,~y=0.6|x=0.4\n",
    )
    .unwrap();
    let out = bin()
        .args(["bn", "learn", "--json", "--params", "mle", "--csv"])
        .arg(&csv)
        .arg("--out")
        .arg(dir.join("s.bif"))
        .output()
        .unwrap();
    let v = ok_json(&out);
    assert!(v["em_iterations"].as_u64().unwrap() >= 1);
    let net = latentbn::bn::bif::read_bif(&dir.join("s.bif")).unwrap();
    net.validate().unwrap();
}

#[test]
fn bootstrap_reports_strength_and_direction_per_pair() {
    let out = bin()
        .args([
            "bn",
            "bootstrap",
            "--resamples",
            "12",
            "--seed",
            "4",
            "--json",
            "--csv",
        ])
        .arg(fixture("bn/asia_sample.csv"))
        .output()
        .unwrap();
    let rows = ok_json(&out);
    let rows = rows.as_array().unwrap();
    assert!(!rows.is_empty());
    for r in rows {
        let (s, d) = (
            r["strength"].as_f64().unwrap(),
            r["direction"].as_f64().unwrap(),
        );
        assert!(s > 0.0 && s <= 1.0 && (0.0..=1.0).contains(&d), "{r}");
        // A strength is a whole number of resamples out of 12.
        assert!((s * 12.0 - (s * 12.0).round()).abs() < 1e-9);
    }
    // smoke → bronc is one of asia's strongest dependencies.
    assert!(rows.iter().any(|r| r["from"] == "smoke"
        && r["to"] == "bronc"
        && r["strength"].as_f64().unwrap() == 1.0
        || r["from"] == "bronc" && r["to"] == "smoke" && r["strength"].as_f64().unwrap() == 1.0));
}

#[test]
fn bad_input_is_one_line_exit_2() {
    let dir = scratch_dir("bn-bad");
    let asia = fixture("bif/asia.bif.gz");
    let q = |args: &[&str]| {
        bin()
            .args(["bn", "query", "--bif"])
            .arg(&asia)
            .args(args)
            .output()
            .unwrap()
    };
    refused(
        &q(&["--target", "lung", "--evidence", "smoke=maybe"]),
        "'maybe' is not a state of 'smoke' (states: yes, no)",
    );
    refused(
        &q(&["--target", "lung", "--evidence", "smok=yes"]),
        "unknown variable 'smok'",
    );
    refused(
        &q(&["--target", "lung", "--soft", "smoke=0.2"]),
        "'smoke': 1 values for 2 states",
    );
    refused(
        &q(&["--target", "tub", "--evidence", "either=no,lung=yes"]),
        "the evidence has probability 0",
    );

    let write = |name: &str, text: &str| -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let bad_bif = write(
        "bad.bif",
        "variable a { type discrete [ 2 ] { x, y }; }\nprobability ( a ) { table 0.5 0.5; }\n",
    );
    let out = bin()
        .args(["bn", "query", "--target", "a", "--bif"])
        .arg(&bad_bif)
        .output()
        .unwrap();
    refused(&out, "bad.bif:2: expected ';', found '0.5'");
    let sum = write(
        "sum.bif",
        "variable a { type discrete [ 2 ] { x, y }; }\nprobability ( a ) { table 0.5, 0.6; }\n",
    );
    let out = bin()
        .args(["bn", "query", "--target", "a", "--bif"])
        .arg(&sum)
        .output()
        .unwrap();
    refused(&out, "a row summing to 1.1");
    let cyc = write(
        "cyc.bif",
        "variable a { type discrete [ 2 ] { x, y }; }\nvariable b { type discrete [ 2 ] { x, y }; }\n\
         probability ( a | b ) { (x) 0.5, 0.5; (y) 0.5, 0.5; }\nprobability ( b | a ) { (x) 0.5, 0.5; (y) 0.5, 0.5; }\n",
    );
    let out = bin()
        .args(["bn", "query", "--target", "a", "--bif"])
        .arg(&cyc)
        .output()
        .unwrap();
    refused(&out, "the graph has a cycle");

    let learn = |csv: &Path, out: &Path| {
        bin()
            .args(["bn", "learn", "--csv"])
            .arg(csv)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let out_bif = dir.join("never.bif");
    refused(
        &learn(&write("ragged.csv", "a,b\nx,y\nx\n"), &out_bif),
        "ragged.csv:3: 1 values where the header has 2",
    );
    refused(
        &learn(&write("empty.csv", ""), &out_bif),
        "empty.csv: no data rows",
    );
    assert!(!out_bif.exists());
    let batch = write(
        "bad.jsonl",
        "{\"targets\": [\"lung\"]}\n{\"targets\": [\"nope\"]}\n",
    );
    let out = bin()
        .args(["bn", "query", "--queries"])
        .arg(&batch)
        .arg("--bif")
        .arg(&asia)
        .output()
        .unwrap();
    refused(&out, "bad.jsonl:2: unknown variable 'nope'");
}

/// `--score bic-tree` and `bdeu-tree`: the score `learn` reports is the written network's
/// under `score`, and the written CPTs tie the rows of configurations that share a leaf —
/// asia's `either` is "tub or lung", so its rows with tub = yes are one.
#[test]
fn learning_with_tree_cpts_ties_rows_and_reports_its_score() {
    let dir = scratch_dir("bn-tree");
    for (tree, table) in [("bic-tree", "bic"), ("bdeu-tree", "bdeu")] {
        let learned = dir.join(format!("asia-{tree}.bif"));
        let v = asia_learn(tree, &learned);
        let rescored = asia_score(tree, &learned);
        assert!((rescored - v["score"].as_f64().unwrap()).abs() < 1e-9 * rescored.abs());
        let net = latentbn::bn::bif::read_bif(&learned).unwrap();
        net.validate().unwrap();
        let tied = (0..net.vars.len()).any(|v| {
            let r = net.vars[v].card();
            let rows: Vec<&[f64]> = net.cpts[v].chunks(r).collect();
            (1..rows.len()).any(|i| rows[..i].contains(&rows[i]))
        });
        assert!(tied, "{tree}: no CPT with tied rows: {:?}", net.parents);
        // Its trees pay for fewer configurations than its tables: the tree score is above the
        // table's.
        assert!(rescored >= asia_score(table, &learned), "{tree}");
    }
}

/// `bn learn --counts`: a table of configurations and their counts — whole, or as two
/// partitions' tables one after the other (a configuration in both) — learns the network the
/// rows learn, to the byte of the BIF, by hill climbing (ALARM) and by the exact search (Asia);
/// a counts table without its column or with a bad count is refused, and the bootstrap
/// refuses counts.
#[test]
fn learning_from_merged_counts_is_learning_from_the_rows() {
    fn count<'a>(rows: &[&'a str]) -> std::collections::BTreeMap<&'a str, usize> {
        let mut c = std::collections::BTreeMap::new();
        rows.iter().for_each(|&r| *c.entry(r).or_default() += 1);
        c
    }
    /// A counts table of `parts`, each partition's configurations in reverse order.
    fn table(header: &str, parts: &[&[&str]]) -> String {
        let mut out = format!("{header},count\n");
        for part in parts {
            for (row, n) in count(part).iter().rev() {
                out.push_str(&format!("{row},{n}\n"));
            }
        }
        out
    }
    let dir = scratch_dir("bn-counts");
    for (sample, method) in [
        ("bn/alarm_sample.csv", "hc"),
        ("bn/asia_sample.csv", "exact"),
    ] {
        let rows_csv = fixture(sample);
        let text = std::fs::read_to_string(&rows_csv).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        let body: Vec<&str> = lines.collect();
        let (a, b) = body.split_at(body.len() / 3);
        assert!(count(a).keys().any(|k| count(b).contains_key(k)));
        let whole = dir.join("counts.csv");
        let parts = dir.join("parts.csv");
        std::fs::write(&whole, table(header, &[&body])).unwrap();
        std::fs::write(&parts, table(header, &[a, b])).unwrap();
        let learn = |flag: &str, data: &Path, out: &Path| {
            let run = bin()
                .args(["bn", "learn", "--json", "--method", method, flag])
                .arg(data)
                .arg("--out")
                .arg(out)
                .output()
                .unwrap();
            let score = ok_json(&run)["score"].as_f64().unwrap();
            (score, std::fs::read(out).unwrap())
        };
        let (s0, bif0) = learn("--csv", &rows_csv, &dir.join("rows.bif"));
        for data in [&whole, &parts] {
            let (s, bif) = learn("--counts", data, &dir.join("counts.bif"));
            assert!(
                (s - s0).abs() <= 1e-9 * s0.abs(),
                "{sample}: {s} against {s0}"
            );
            assert!(
                bif == bif0,
                "{sample}: {} learns another network",
                data.display()
            );
        }
    }
    let rows_csv = fixture("bn/asia_sample.csv");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "asia,tub,count\nno,no,x\n").unwrap();
    let out = dir.join("never.bif");
    for (data, says) in [
        (&rows_csv, "no 'count' column"),
        (&bad, "bad.csv:2: 'count' is 'x'"),
    ] {
        let run = bin()
            .args(["bn", "learn", "--counts"])
            .arg(data)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        refused(&run, says);
        assert!(!out.exists());
    }
    let run = bin()
        .args(["bn", "bootstrap", "--counts"])
        .arg(dir.join("counts.csv"))
        .output();
    refused(&run.unwrap(), "the bootstrap resamples rows");
    let _ = std::fs::remove_dir_all(&dir);
}
