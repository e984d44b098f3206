#!/usr/bin/env bash
# The 1,000-experiment sweep of benches/sweep_native.py on an earlier commit's Python
# package (default dd338b9: the FMU on Dask, before the native default), on the FMU packed
# now: BENCHMARKS.md, 'The Python module'. Run beside benches/sweep_native.py under
# the same load.
#   bash benches/sweep_before.sh [COMMIT [KP_COLUMNS]]   (KP_COLUMNS of 40, 25 experiments each; needs .venv-native with dask: pip install './python[sweep]')
set -euo pipefail
cd "$(dirname "$0")/.."
commit="${1:-dd338b9}"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
git archive "$commit" python | tar -x -C "$dir"
# A file, not stdin: Dask's worker processes re-import the main module.
cat > "$dir/sweep_before.py" <<'PY'
import os, sys, time
sys.path.insert(0, os.environ["BEFORE"])
import numpy as np
import reflexstance
assert reflexstance.__file__.startswith(os.environ["BEFORE"]), reflexstance.__file__
from reflexstance import sweep

if __name__ == "__main__":
    kps = np.linspace(20, 300, 40).tolist()[:int(sys.argv[1]) if len(sys.argv) > 1 else None]
    kvs = np.linspace(2, 30, 25).tolist()
    t0 = time.perf_counter()
    rows = sweep.sweep(kps, kvs, (0.05,), n_workers=2, fmu=os.environ["REFLEXSTANCE_FMU"])
    print(f"{os.environ['COMMIT']}: {len(rows)} rows in {time.perf_counter() - t0:.2f} s")
PY
REFLEXSTANCE_FMU="${REFLEXSTANCE_FMU:-$PWD/target/fmu/ReflexStance.fmu}" BEFORE="$dir/python" COMMIT="$commit" \
    .venv-native/bin/python "$dir/sweep_before.py" "${@:2}"
