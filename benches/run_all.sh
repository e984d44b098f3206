#!/usr/bin/env bash
# Runs the benchmarks of BENCHMARKS.md and writes the log to OUT_DIR/run_all.log.
#
#   bash benches/run_all.sh [--quick] [OUT_DIR]   # OUT_DIR default out/bench
#       everything: ~15 min on 2 cores, most of it jitcdde, fmpy and the N = 10,000 sweep;
#       --quick: shorter experiments, smaller sweeps (~3 min)
#
# Python: $PYTHON (default /tmp/pyenv/bin/python) with jitcdde, fmpy, numpy.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-/tmp/pyenv/bin/python}
QUICK=
OUT=out/bench
for arg in "$@"; do
  if [ "$arg" = "--quick" ]; then QUICK=--quick; else OUT=$arg; fi
done
mkdir -p "$OUT"
exec > >(tee "$OUT/run_all.log") 2>&1

echo "== machine"; date -u; lscpu | grep -E "^Model name|^CPU\(s\)|^Thread"; uptime
git log -1 --format="commit %h %s" 2>/dev/null || true

cargo run --release -q -- pack
cargo build --release -q --workspace --examples
"$PY" -c "import sys; from pathlib import Path; sys.path.insert(0, 'benches'); \
from compare_jitcdde import torque_values, write_torque; write_torque(Path('$OUT/torque.txt'), torque_values())"

echo; echo "== 60 s perturbed stance, 1 ms communication steps, the default tolerance (median of 7; wall and thread CPU)"
for gains in "50 10" "200 20" "1000 10"; do
  set -- $gains
  echo "-- kp=$1 kv=$2, through the C API of the packed FMU"
  ./target/release/examples/experiment --torque "$OUT/torque.txt" --kp "$1" --kv "$2" --repeat 7
  echo "-- kp=$1 kv=$2, in-process Simulation (solver counters)"
  ./target/release/examples/experiment --torque "$OUT/torque.txt" --kp "$1" --kv "$2" --repeat 7 --direct
done

echo; echo "== cost per call, work per simulated second"
./target/release/examples/call_cost

echo; echo "== side by side with jitcdde"
if [ "$QUICK" = "--quick" ]; then "$PY" benches/compare_jitcdde.py --quick; else "$PY" benches/compare_jitcdde.py --repeat 7; fi

echo; echo "== through fmpy"
"$PY" benches/fmpy_overhead.py --repeat "$([ "$QUICK" = "--quick" ] && echo 2 || echo 5)" 2>&1 | grep -v "^Warning: missing input"

echo; echo "== scaling: grid sweep of 10 s pulse experiments on a rayon pool"
if [ "$QUICK" = "--quick" ]; then N=100,1000; else N=100,1000,10000; fi
./target/release/examples/sweep --n "$N" --threads 1,2

if [ "$QUICK" != "--quick" ]; then
  echo; echo "== criterion microbenchmarks"
  cargo bench -p reflex-dde --bench dde && cargo bench -p reflex-cli --bench fmu
fi
echo; echo "done: $OUT/run_all.log"
