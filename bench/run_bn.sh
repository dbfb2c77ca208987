#!/usr/bin/env bash
# Side-by-side BN benchmarks against pgmpy 1.1.2 on this machine (see BENCHMARKS.md).
#   bash bench/run_bn.sh [PYTHON]     PYTHON: an interpreter with pgmpy==1.1.2
set -euo pipefail
cd "$(dirname "$0")/.."
py=${1:-../venv-bn/bin/python}
out=$(mktemp -d)
cargo build --release --locked --examples --bin latentbn
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
ex=${CARGO_TARGET_DIR:-target}/release/examples
echo "# hill climbing, BIC, 5000 rows of ALARM; pgmpy under five hash seeds (its tie order)"
for h in 0 1 2 3 4; do
  PYTHONHASHSEED=$h "$py" bench/pgmpy_hc.py "$out" 5000 0
  echo "  pgmpy SHD to truth: $("$bin" bn shd --bif "$out/alarm_true.bif" --bif "$out/pgmpy_hc.bif")"
done
for cr in "1 0" "1 2" "2 2"; do
  set -- $cr
  for s in 0 1 2 3 4 5 6 7 8 9; do
    # wall: the whole process (read the CSV, learn, write the BIF)
    /usr/bin/time -f %e -o "$out/wall" "$bin" bn learn --csv "$out/alarm_5000.csv" --chains $1 \
      --restarts $2 --seed $s --json --out "$out/ours.bif" > "$out/learn.json"
    python3 -c "import json; d=json.load(open('$out/learn.json')); print('latentbn chains=$1 restarts=$2 seed=$s', d['score'], d['seconds'], end=' ')"
    echo "wall $(cat "$out/wall") SHD $("$bin" bn shd --bif "$out/alarm_true.bif" --bif "$out/ours.bif")"
  done
done
echo "# junction tree vs VariableElimination, 100 random queries with 3 observed variables"
for n in alarm hepar2 win95pts andes pathfinder munin; do
  "$py" bench/pgmpy_ve.py $n 100 "$out"
  "$ex/jtree_throughput" tests/fixtures/bif/$n.bif.gz "$out/${n}_queries.jsonl" "$out/${n}_answers.jsonl" 20
done
