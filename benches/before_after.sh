#!/usr/bin/env bash
# Before and after: builds crates/cli/examples/experiment.rs (of HEAD) against an older
# commit of the crate and runs it alternately with HEAD's, thread CPU time and errors.
#
#   bash benches/before_after.sh [BASE_COMMIT [WORK_DIR]]     # default db662b2, a temporary dir
#
# The old crate is unpacked with `git archive` into WORK_DIR (emptied first) and
# built there with its own target directory (~5 min). If the old importer lacks
# LoadedFmu::set_reals (used by the example), the same few lines are added to it.
set -euo pipefail
cd "$(dirname "$0")/.."
BASE=${1:-db662b2}
WORK=${2:-$(mktemp -d)}
PY=${PYTHON:-/tmp/pyenv/bin/python}
rm -rf "$WORK" && mkdir -p "$WORK"
git archive "$BASE" | tar -x -C "$WORK"
mkdir -p "$WORK/examples" && cp crates/cli/examples/experiment.rs "$WORK/examples/"
grep -q "fn set_reals" "$WORK/src/cli/importer.rs" || "$PY" - "$WORK/src/cli/importer.rs" <<'PYEOF'
import sys
p = sys.argv[1]
s = open(p).read()
s = s.replace("    pub fn get_reals(&mut self", """    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        let status = unsafe { (self.api.set_real)(self.component, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        if status <= 1 { Ok(()) } else { check(status, "fmi2SetReal").map(|_| ()) }
    }

    pub fn get_reals(&mut self""", 1)
open(p, "w").write(s)
PYEOF
(cd "$WORK" && CARGO_TARGET_DIR="$WORK/target" cargo build --release -q --example experiment && CARGO_TARGET_DIR="$WORK/target" cargo run --release -q -- pack)
cargo run --release -q -- pack && cargo build --release -q --example experiment
mkdir -p out/bench
"$PY" -c "import sys; from pathlib import Path; sys.path.insert(0, 'benches'); \
from compare_jitcdde import torque_values, write_torque; write_torque(Path('out/bench/torque.txt'), torque_values())"
for gains in "50 10" "200 20"; do
  set -- $gains
  ./target/release/examples/experiment --torque out/bench/torque.txt --kp "$1" --kv "$2" --tol 1e-11 --direct --out "out/bench/ref_$1.txt" > /dev/null
done
for round in 1 2; do
  for gains in "50 10" "200 20"; do
    set -- $gains
    for side in before after; do
      if [ $side = before ]; then ex="$WORK/target/release/examples/experiment"; fmu="$WORK/target/fmu/ReflexStance.fmu"
      else ex=./target/release/examples/experiment; fmu=target/fmu/ReflexStance.fmu; fi
      for mode in capi --direct; do
        flag=$([ $mode = capi ] && echo "" || echo --direct)
        out=$("$ex" --torque out/bench/torque.txt --fmu "$fmu" --kp "$1" --kv "$2" --repeat 5 $flag --out "out/bench/ba_${side}_$1.txt")
        err=$("$PY" -c "import numpy as np; a=np.loadtxt('out/bench/ba_${side}_$1.txt')[:,1]; r=np.loadtxt('out/bench/ref_$1.txt')[:,1]; print('%.2e' % abs(a-r).max())")
        echo "round $round kp=$1 kv=$2 $side $mode: $(echo "$out" | grep -o '"median_cpu_s": [0-9.]*\|"steps": [0-9]*' | tr '\n' ' ') max_err=$err"
      done
    done
  done
done
