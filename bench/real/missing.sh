#!/usr/bin/env bash
# Issue 28, item 5: the real data sets with 2 % of their stream cells missing (blank or NA,
# bench/real/blank.py) beside the complete data, the default `latentbn run` on each.
#
# Usage: bash bench/real/missing.sh [OUT] [SPLIT_SEEDS...]   (default: out/missing, seeds 0 1)
# Prints per data set and split: the digits' held-out accuracy, Sachs' SHD and skeleton F1,
# and each run's time, complete and with gaps.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/missing}
shift || true
seeds=("${@:-0 1}")
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
[ -x "$bin" ] || cargo build --release
for seed in ${seeds[@]}; do
  python3 bench/real/make_real.py "$out/data-$seed" --seed "$seed"
  for set in sachs mfeat; do
    python3 bench/real/blank.py "$out/data-$seed/$set" "$out/data-$seed/$set-na" --seed "$seed"
    for v in "$set" "$set-na"; do
      "$bin" run --data "$out/data-$seed/$v" --out "$out/$v-$seed" --no-figures --no-comparison \
        > /dev/null
    done
  done
done
python3 - "$out" ${seeds[@]} <<'PY'
import json, sys
out, seeds = sys.argv[1], sys.argv[2:]
def f1(p, r):
    return 2 * p * r / (p + r) if p + r else 0.0
print("| data | split | complete | 2 % missing | time complete / missing (s) |")
print("|---|---|---|---|---|")
for s in seeds:
    for name in ["mfeat", "sachs"]:
        cells, times = [], []
        for v in [name, name + "-na"]:
            r = json.load(open(f"{out}/{v}-{s}/report.json"))
            times.append(r["seconds"]["total"])
            if name == "mfeat":
                cells.append(f"{100 * r['accuracy']:.1f} % (5-NN {100 * r['baseline_accuracy']:.1f} %)")
            else:
                truth = {tuple(sorted(x)) for x in r["true_edges"]}
                learned = {tuple(sorted(x)) for x in r["edges"]}
                p = len(truth & learned) / max(len(learned), 1)
                rc = len(truth & learned) / max(len(truth), 1)
                cells.append(f"SHD {r['shd']}, F1 {f1(p, rc):.2f}")
        print(f"| {name} | {s} | {cells[0]} | {cells[1]} | {times[0]:.0f} / {times[1]:.0f} |")
PY
