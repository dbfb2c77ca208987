#!/usr/bin/env bash
# Hill climbing with BIC across standard networks and seeds (issue 28, item 7): pgmpy 1.1.2
# under five hash seeds against `latentbn bn learn` (defaults) under seeds 0-4, on one forward
# sample of each network (forward-sampling seeds SAMPLES, default "0"). Prints one line per run:
# network, sample, side, seed, BIC, seconds.
#   [SAMPLES="0 1 2"] bash bench/hc_seeds.sh PYTHON [ROWS] [NETS...]
# (PYTHON: an interpreter with pgmpy==1.1.2)
set -euo pipefail
cd "$(dirname "$0")/.."
py=$1; rows=${2:-5000}; shift 2 || true
nets=("${@:-alarm child insurance}")
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
out=$(mktemp -d)
for net in ${nets[@]}; do
  for k in ${SAMPLES:-0}; do
    for h in 0 1 2 3 4; do
      echo "$net $k pgmpy $h $(PYTHONHASHSEED=$h "$py" bench/hc_seeds.py "$net" "$out" "$rows" "$k")"
    done
    for s in 0 1 2 3 4; do
      TIMEFORMAT=%3R
      { time "$bin" bn learn --csv "$out/${net}_${rows}_${k}.csv" --seed $s --json \
        --out "$out/ours.bif" > "$out/learn.json"; } 2> "$out/wall"
      echo "$net $k latentbn $s $(cat "$out/learn.json") wall $(cat "$out/wall")"
    done
  done
done
