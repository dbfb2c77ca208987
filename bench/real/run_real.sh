#!/usr/bin/env bash
# The real data sets beside the naive discretisers: makes sachs/ and mfeat/ for each split
# seed (bench/real/make_real.py), runs the default `latentbn run` on each, and prints the
# discretisers' table (bench/real/table.py) from the run directories.
#
# Usage: bash bench/real/run_real.sh [OUT] [SEEDS...]     (default: out/real, seeds 0 1 2)
# Each run's time is in its report.json (seconds); the binary is the release build.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/real}
shift || true
seeds=("${@:-0 1 2}")
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
[ -x "$bin" ] || cargo build --release
for seed in ${seeds[@]}; do
  python3 bench/real/make_real.py "$out/data-$seed" --seed "$seed"
  for set in sachs mfeat; do
    "$bin" run --data "$out/data-$seed/$set" --out "$out/$set-$seed" --no-figures --json \
      > "$out/$set-$seed.json"
  done
done
python3 bench/real/table.py "$out"/*-[0-9]*/
