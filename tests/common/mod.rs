//! Helpers shared by the integration tests: running the binary and judging its exit, scratch
//! directories and fixtures, a small trained run, and brute-force enumeration of small networks.

mod small_run;

pub use small_run::{SMALL, small_config, small_run, small_world};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The `latentbn` binary this test build made.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_latentbn"))
}

/// A path under the temporary directory, unique to this call (every test of the crate runs in
/// one process), that does not exist yet; removed with what is in it when the [`Scratch`] is
/// dropped, unless the test is failing (then it stays, to be looked at).
pub fn scratch(name: &str) -> Scratch {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("latentbn-{name}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    Scratch(dir)
}

/// [`scratch`], created.
pub fn scratch_dir(name: &str) -> Scratch {
    let dir = scratch(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A scratch path ([`scratch`]), used as a `Path`.
#[derive(Debug)]
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A file under `tests/fixtures/`.
pub fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures")).join(rel)
}

/// The JSON object a successful command printed on stdout.
pub fn ok_json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// A generator (`args`, e.g. `["grasp", "generate"]`) given bad `flags`: refused (see
/// [`refused`]) without leaving its output directory behind.
pub fn generate_refused(args: &[&str], flags: &[&str], needle: &str) {
    let dir = scratch("generate-refused");
    let r = bin()
        .args(args)
        .arg("--out")
        .arg(&dir)
        .args(flags)
        .output()
        .unwrap();
    refused(&r, needle);
    assert!(!dir.exists(), "{flags:?} left {dir:?} behind");
}

/// The contract for bad input: exit code 2 and one line on stderr that contains `needle`.
/// Returns that line.
pub fn refused(out: &Output, needle: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected '{needle}': exit {:?}, stderr {err}",
        out.status.code()
    );
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "'{err}' lacks '{needle}'");
    err
}

/// The hard evidence of a pgmpy query fixture (`{"evidence": {variable: state, …}}`) as our
/// engine takes it, by the network's names.
pub fn pgmpy_evidence(
    net: &latentbn::bn::network::Network,
    query: &serde_json::Value,
) -> Vec<(usize, latentbn::bn::evidence::Evidence)> {
    query["evidence"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(var, state)| {
            let v = net.index_of(var).unwrap();
            let k = net.vars[v]
                .states
                .iter()
                .position(|s| s == state.as_str().unwrap())
                .unwrap();
            (v, latentbn::bn::evidence::Evidence::Hard(k))
        })
        .collect()
}
