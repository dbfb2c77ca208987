//! The rerun log of a small run: an `.rrd` written by `latentbn run --rerun save` decodes to
//! chunks on the expected entity paths; the in-memory log of the library holds the same.

use crate::common::{bin, refused, scratch, small_config, small_run, small_world};
use latentbn::rerun_log::{Logger, Sink};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::BTreeSet;

fn entity_paths(msgs: impl IntoIterator<Item = LogMsg>) -> BTreeSet<String> {
    msgs.into_iter()
        .filter_map(|m| match m {
            LogMsg::ArrowMsg(_, arrow) => Some(
                Chunk::from_arrow_msg(&arrow)
                    .expect("a chunk")
                    .entity_path()
                    .to_string(),
            ),
            _ => None,
        })
        .collect()
}

fn expect_paths(paths: &BTreeSet<String>) {
    for p in [
        "/streams/upos/latent/points",
        "/streams/upos/latent/inducing",
        "/streams/upos/latent/variance",
        "/streams/fcfg/bound",
        "/network",
        "/confusion/network",
        "/confusion/baseline",
        "/affordance/mug_0/pouring",
        "/affordance/hammer_0/tool-use",
    ] {
        assert!(paths.contains(p), "no {p} in {paths:?}");
    }
}

#[test]
fn a_run_logs_every_part_to_its_entity_path() {
    let dir = scratch("rerun-lib");
    let (data, model, evaluation) = small_run(&dir);
    let data_dir = dir.join("data");
    let run = latentbn::figures::Run {
        model: &model,
        evaluation: &evaluation,
        data: Some((&data, data_dir.as_path())),
    };
    let (log, storage) = Logger::memory().unwrap();
    log.run(&run).unwrap();
    log.flush().unwrap();
    expect_paths(&entity_paths(storage.take()));
}

#[test]
fn run_saves_an_rrd_and_bad_sinks_are_refused() {
    let dir = scratch("rerun-cli");
    small_world(&dir.join("data"));
    let config = small_config(&dir);
    let rrd = dir.join("run.rrd");
    let r = bin()
        .args(["run", "--no-figures", "--data"])
        .arg(dir.join("data"))
        .arg("--out")
        .arg(dir.join("run"))
        .arg("--config")
        .arg(&config)
        .arg("--rerun")
        .arg("save")
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
    let reader = std::io::BufReader::new(std::fs::File::open(&rrd).unwrap());
    let msgs: Vec<LogMsg> = DecoderApp::decode_lazy(reader)
        .map(|m| m.expect("a message"))
        .collect();
    expect_paths(&entity_paths(msgs));

    assert_eq!(Sink::parse(&["spawn".into()]), Ok(Sink::Spawn));
    let url = "rerun+http://127.0.0.1:9/proxy";
    assert_eq!(
        Sink::parse(&["connect".into(), url.into()]),
        Ok(Sink::Connect(Some(url.into())))
    );
    let e = Sink::parse(&["connect".into(), "127.0.0.1:9".into()]).unwrap_err();
    assert!(e.contains("rerun+http://HOST:PORT/proxy"), "{e}");
    let r = bin()
        .args(["run", "--out"])
        .arg(dir.join("run2"))
        .args(["--rerun", "upload", "x"])
        .output()
        .unwrap();
    refused(
        &r,
        "--rerun upload x: expected 'save FILE.rrd', 'spawn' or 'connect [ADDR]'",
    );
    assert!(
        !dir.join("run2").exists(),
        "a refused flag left output behind"
    );
}
