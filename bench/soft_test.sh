#!/usr/bin/env bash
# Variant S2's test (docs/notebook.md, 2026-12-25): the default run on fresh grasp worlds and
# digits splits, each report's hard and soft columns read side by side (bench/soft_test.py).
#
# Usage: bash bench/soft_test.sh OUT "70 71 ..." "50 51 ..."   (worlds, digits splits)
set -euo pipefail
cd "$(dirname "$0")/.."
out=$1; worlds=$2; splits=$3
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
mkdir -p "$out"
for s in $worlds; do
  [ -f "$out/world$s/streams.json" ] || "$bin" grasp generate --seed "$s" --out "$out/world$s" >/dev/null
  [ -f "$out/grasp-$s/report.json" ] ||
    "$bin" run --data "$out/world$s" --out "$out/grasp-$s" --no-figures >/dev/null
done
for s in $splits; do
  [ -f "$out/data-$s/mfeat/streams.json" ] || python3 bench/real/make_real.py "$out/data-$s" --seed "$s" >/dev/null
  [ -f "$out/mfeat-$s/report.json" ] ||
    "$bin" run --data "$out/data-$s/mfeat" --out "$out/mfeat-$s" --no-figures >/dev/null
done
python3 bench/soft_test.py "$out"
