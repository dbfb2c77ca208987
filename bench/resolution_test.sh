#!/usr/bin/env bash
# Variants R1 and R2's test (docs/notebook.md, *Each stream's resolution by a held-out sweep*):
# fresh digits splits (whole views and every view cut to 16 columns), Sachs splits, grasp worlds
# and a 40-stream generated world, each run with the defaults and with each variant's
# configuration (bench/resolution/*.toml); bench/resolution_test.py reads the lines.
#
# Usage: bash bench/resolution_test.sh OUT "60 61 ..." "80 81 ..." GENSEED [LABEL...]
#   (digits/Sachs split seeds, grasp world seeds, the 40-stream world's seed; labels default
#   to "base r1 r2"; a run whose report exists is kept)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
out=$1; splits=$2; worlds=$3; gen=$4; shift 4
labels=${*:-base r1 r2}
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
mkdir -p "$out"
cd "$out"
sets=()
for s in $splits; do
  [ -f "data-$s/mfeat/streams.json" ] || python3 "$root/bench/real/make_real.py" "data-$s" --seed "$s" >/dev/null
  [ -f "narrow-$s/mfeat/streams.json" ] ||
    python3 "$root/bench/real/make_real.py" "narrow-$s" --seed "$s" --view-columns 16 >/dev/null
  sets+=("data-$s/mfeat" "narrow-$s/mfeat" "data-$s/sachs")
done
for s in $worlds; do
  [ -f "grasp-$s/streams.json" ] || "$bin" grasp generate --seed "$s" --out "grasp-$s" >/dev/null
  sets+=("grasp-$s")
done
[ -f "gen40-$gen/streams.json" ] ||
  "$bin" streams generate --streams 40 --rows 20000 --seed "$gen" --out "gen40-$gen" >/dev/null
sets+=("gen40-$gen")
for label in $labels; do
  config=()
  [ "$label" = base ] || config=(--config "$root/bench/resolution/$label.toml")
  for d in "${sets[@]}"; do
    run="runs/$label/${d//\//_}"
    [ -f "$run/report.json" ] || "$bin" run --data "$d" --out "$run" --no-figures "${config[@]}" >/dev/null
  done
done
python3 "$root/bench/resolution_test.py" "$PWD" $labels
