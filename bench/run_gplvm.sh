#!/usr/bin/env bash
# Side-by-side GP-LVM benchmarks against GPy 1.15 on this machine (see BENCHMARKS.md).
#   bash bench/run_gplvm.sh [PYTHON]     PYTHON: an interpreter with bench/requirements.txt
set -euo pipefail
cd "$(dirname "$0")/.."
py=${1:-../venv/bin/python}
oil=tests/fixtures/oil/DataTrn.txt
cargo build --release --locked --examples --bin latentbn
ex=${CARGO_TARGET_DIR:-target}/release/examples
bin=${CARGO_TARGET_DIR:-target}/release/latentbn
echo "# (1) one bound+gradient evaluation, oil N=1000 D=12, Q=10 M=30"
"$ex/gplvm_eval" oil "$oil" 10 30 200
"$py" bench/gpy_eval.py oil "$oil" 10 30 50
OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 "$py" bench/gpy_eval.py oil "$oil" 10 30 50
echo "# (2) full fit, 1000 iterations / evaluations, five seeds each"
for s in 0 1 2 3 4; do
  "$bin" gplvm fit --csv "$oil" --latent 10 --inducing 30 --iters 1000 --no-prior --seed $s --json --out /tmp/latentbn-bench.json
  "$py" bench/gpy_fit.py "$oil" 10 30 1000 $s
done
echo "# (2b) the same three GPy starting points for both optimisers"
for s in 0 1 2; do
  "$py" bench/gpy_init.py "$oil" 10 30 $s /tmp/latentbn-gpyinit.json
  "$ex/gplvm_fit_from" "$oil" /tmp/latentbn-gpyinit.json 1000
done
echo "# (3) N=100000 synthetic rows, D=12, Q=5, M=50"
/usr/bin/time -f "peak RSS %M KiB" "$ex/gplvm_eval" synthetic 100000 12 5 50 3
