#!/usr/bin/env bash
# The whole test suite, from a fresh clone: builds the FMU, installs the Python test tools in
# .venv (fmpy, fmu-manipulation-toolbox, jitcdde, ...), runs the Rust tests, then the Python
# tests that load the packed FMU the way users do.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== build and pack the FMU"
cargo run --release --quiet -- pack

echo "== Python test environment (.venv)"
if [[ ! -x .venv/bin/python ]] || ! .venv/bin/python -c "import fmpy, pytest" 2>/dev/null; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt

echo "== Rust tests"
cargo test --release

echo "== Python tests on the packed FMU"
REFLEXSTANCE_FMU="$PWD/target/fmu/ReflexStance.fmu" .venv/bin/python -m pytest tests/python -q
