#!/usr/bin/env bash
# Issue 14's cold-build measurement: a fresh clone of this repository beside it (so that
# ../shared resolves), an empty target directory, the README's two commands in order with
# `--timings`, then the test command again after a one-line change in src/. Prints seconds;
# the timings report is in $TARGET/cargo-timings/. About 25 minutes on 2 cores.
#   bash bench/cold_build.sh [TARGET_DIR]
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
clone="$(dirname "$repo")/latentbn-cold-$$"
export CARGO_TARGET_DIR="${1:-/tmp/latentbn-cold-target-$$}"
rm -rf "$CARGO_TARGET_DIR"
git clone -q "$repo" "$clone"
cd "$clone"
t0=$(date +%s)
cargo run --release --timings -- run --out run > run.log 2>&1
t1=$(date +%s)
cargo test --release --locked > test.log 2>&1
t2=$(date +%s)
echo "// one-line change" >> src/linalg.rs
cargo test --release --locked > test2.log 2>&1
t3=$(date +%s)
echo "first README command (build + run): $((t1 - t0)) s"
echo "second README command right after:   $((t2 - t1)) s"
echo "test after a one-line change:        $((t3 - t2)) s"
echo "timings: $CARGO_TARGET_DIR/cargo-timings/cargo-timing.html; logs in $clone"
