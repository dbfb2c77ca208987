#!/usr/bin/env bash
# Grasp-world generation time: the default size and 10x the grasps per object, three runs each.
#   bash bench/run_grasp.sh
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
cargo build --release --quiet
bin="$target/release/latentbn"
out="$(mktemp -d)"
for g in 64 640; do
  for run in 1 2 3; do
    /usr/bin/time -f "grasps/object=$g run=$run wall=%es user=%Us maxrss=%MkB" \
      "$bin" grasp generate --out "$out/w$g" --grasps-per-object "$g" --json >/dev/null
  done
done
rm -rf "$out"
