#!/usr/bin/env bash
# Side-by-side BN benchmarks against pgmpy 1.1.2 on this machine (see BENCHMARKS.md).
#   bash bench/run_bn.sh [PYTHON] [PART]   PYTHON: an interpreter with pgmpy==1.1.2;
#                                          PART: hc, restarts or jtree (all three by default)
set -euo pipefail
cd "$(dirname "$0")/.."
py=${1:-../venv-bn/bin/python}
part=${2:-all}
out=$(mktemp -d)
cargo build --release --locked --examples --bin latentbn
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
ex=${CARGO_TARGET_DIR:-target}/release/examples
want() { [ "$part" = all ] || [ "$part" = "$1" ]; }
"$py" bench/pgmpy_hc.py "$out" 5000 0 > /dev/null  # the data and the true network
echo "  true network: $("$bin" bn score --csv "$out/alarm_5000.csv" --bif "$out/alarm_true.bif")"
if want hc; then
echo "# hill climbing, BIC, 5000 rows of ALARM; pgmpy under five hash seeds (its tie order)"
for h in 0 1 2 3 4; do
  PYTHONHASHSEED=$h "$py" bench/pgmpy_hc.py "$out" 5000 0
  echo "  pgmpy SHD to truth: $("$bin" bn shd --bif "$out/alarm_true.bif" --bif "$out/pgmpy_hc.bif")"
done
for cr in "1 0" "1 2" "2 2"; do
  set -- $cr
  for s in 0 1 2 3 4 5 6 7 8 9; do
    # wall: the whole process (read the CSV, learn, write the BIF)
    TIMEFORMAT=%3R
    { time "$bin" bn learn --csv "$out/alarm_5000.csv" --chains $1 --restarts $2 --seed $s \
      --json --out "$out/ours.bif" > "$out/learn.json"; } 2> "$out/wall"
    python3 -c "import json; d=json.load(open('$out/learn.json')); print('latentbn chains=$1 restarts=$2 seed=$s', d['score'], d['seconds'], end=' ')"
    echo "wall $(cat "$out/wall") SHD $("$bin" bn shd --bif "$out/alarm_true.bif" --bif "$out/ours.bif")"
  done
done
fi
if want restarts; then
echo "# what closes the gap to the true network's BIC: more chains and restarts"
for cr in "2 10" "4 10" "2 50"; do
  set -- $cr
  for s in 0 1 2 3 4 5 6 7 8 9; do
    "$bin" bn learn --csv "$out/alarm_5000.csv" --chains $1 --restarts $2 --seed $s --json \
      --out "$out/ours.bif" > "$out/learn.json"
    python3 -c "import json; d=json.load(open('$out/learn.json')); print('latentbn chains=$1 restarts=$2 seed=$s', d['score'], d['seconds'])"
  done
done
fi
want jtree || exit 0
echo "# junction tree vs VariableElimination, 100 random queries with 3 observed variables"
for n in alarm hepar2 win95pts andes pathfinder munin; do
  "$py" bench/pgmpy_ve.py $n 100 "$out"
  "$ex/jtree_throughput" tests/fixtures/bif/$n.bif.gz "$out/${n}_queries.jsonl" "$out/${n}_answers.jsonl" 20
done
