#!/usr/bin/env bash
# Table I, structure and states on several grasp worlds, for each configuration given:
#   bench/worlds.sh BIN OUTDIR "1 2 3" default paper
# generates the world of each seed (default size), runs `latentbn run` with each preset on it
# and prints one line per (seed, preset) from the run's report.json (bench/worlds_table.py).
set -euo pipefail
bin=$1; out=$2; seeds=$3; shift 3
mkdir -p "$out"
for s in $seeds; do
  [ -f "$out/world$s/streams.json" ] || "$bin" grasp generate --seed "$s" --out "$out/world$s" >/dev/null
  for p in "$@"; do
    /usr/bin/time -f "%e" -o "$out/run$s-$p.time" \
      "$bin" run --data "$out/world$s" --preset "$p" --out "$out/run$s-$p" --no-figures >/dev/null
  done
done
python3 "$(dirname "$0")/worlds_table.py" "$out" $seeds -- "$@"
