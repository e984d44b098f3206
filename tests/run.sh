#!/usr/bin/env bash
# The whole test suite, from a fresh clone: builds the FMU, installs the Python test tools in
# .venv (fmpy, fmu-manipulation-toolbox, jitcdde, ...), runs the Rust tests, then the Python
# tests that load the packed FMU the way users do (test_fmu_portable.py builds the glibc-2.17
# FMU with cargo-zigbuild and zig, installed from PyPI into ~/.cache/reflexstance the first time;
# test_fmu_platforms.py the FMUs for every platform, run under wine64 and qemu-aarch64).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== build and pack the FMU"
cargo run --release --quiet -- pack

echo "== Python test environment (.venv)"
if [[ ! -x .venv/bin/python ]] || ! .venv/bin/python -c "import fmpy, pytest" 2>/dev/null; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt

echo "== layering: no import cycle between the modules of any crate"
python3 tools/module_cycles.py

echo "== Rust tests"
cargo test --release --workspace

echo "== everything else builds: the criterion benches, the cargo-fuzz targets, the scripts"
# `cargo test` builds the tests and examples; nothing else would build the benches, the fuzz
# crate (its own workspace) or the bench scripts, and what no test builds rots. The fuzz
# targets are checked on stable (linking them needs nightly's sanitizers, fuzz/run.sh);
# tests/fmi3_importer is built and run below.
cargo build --release --quiet --workspace --benches
CARGO_TARGET_DIR=target/fuzz-check cargo check --quiet --manifest-path fuzz/Cargo.toml --bins
for script in benches/*.sh fuzz/run.sh tests/leaks/run.sh; do bash -n "$script"; done
python3 -c 'import ast, sys; [ast.parse(open(f).read(), f) for f in sys.argv[1:]]' benches/*.py

echo "== fuzzing, short form (stable driver, fixed seed, 20 s per target)"
FUZZ_ENGINE=stable bash fuzz/run.sh 20

echo "== valgrind: leaks and invalid accesses of the packed FMU"
command -v valgrind >/dev/null || { apt-get update -qq && apt-get install -y -qq valgrind >/dev/null; }
bash tests/leaks/run.sh

echo "== a second FMI 3.0 importer: the Rust fmi crate (rust-fmi) on the packed FMI 3 FMU"
# fmi-sys writes its bindings with bindgen, which loads libclang; gcc's stddef.h stands in
# for clang's own headers. Its own workspace and target dir (tests/fmi3_importer/Cargo.toml), built
# unoptimised: the check runs in a second either way, and its ~130 crates (bindgen, zip)
# build in 1.5 min instead of 5-10 on two cores.
ldconfig -p | grep -q 'libclang[-.0-9]*so' || { apt-get update -qq && apt-get install -y -qq libclang1 >/dev/null; }
BINDGEN_EXTRA_CLANG_ARGS="-I$(dirname "$(gcc -print-file-name=include/stddef.h)")" CARGO_TARGET_DIR=target/fmi3-importer \
    cargo run --quiet --manifest-path tests/fmi3_importer/Cargo.toml -- \
    target/fmu/fmi3/ReflexStance.fmu resources/reference/pulse_kp50_kv10.csv

echo "== other platforms: cross toolchains, wine64, qemu-user (Debian packages, installed once)"
# pack --all-platforms links the Windows DLL with mingw-w64 and the universal macOS library with
# llvm-lipo; tests/python/test_fmu_platforms.py runs the DLL under wine64 and the aarch64 library
# under qemu-aarch64 with the cross sysroot. Cost: 48 s to install from nothing, 0 s after.
missing=()
command -v x86_64-w64-mingw32-gcc >/dev/null || missing+=(gcc-mingw-w64-x86-64)
command -v wine64 >/dev/null || [[ -x /usr/lib/wine/wine64 ]] || missing+=(wine64)
command -v qemu-aarch64 >/dev/null || missing+=(qemu-user)
command -v aarch64-linux-gnu-gcc >/dev/null || missing+=(gcc-aarch64-linux-gnu)
[[ -e /usr/aarch64-linux-gnu/lib/ld-linux-aarch64.so.1 ]] || missing+=(libc6-dev-arm64-cross)
command -v llvm-lipo >/dev/null || compgen -G "/usr/lib/llvm-*/bin/llvm-lipo" >/dev/null || missing+=(llvm)
if [[ ${#missing[@]} -gt 0 ]]; then
    echo "installing ${missing[*]}"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

echo "== the Python wheels (maturin --zig: manylinux2014 x86-64 and aarch64; Windows with mingw-w64)"
bash tools/build_wheels.sh x86_64-unknown-linux-gnu aarch64-unknown-linux-gnu x86_64-pc-windows-gnu

echo "== Python tests on the packed FMU"
REFLEXSTANCE_FMU="$PWD/target/fmu/ReflexStance.fmu" .venv/bin/python -m pytest tests/python -q

# The native module in a venv of its own, as a user installs it: pip installs the x86-64 wheel
# built above, on a PATH without cargo (so nothing is compiled here). Not in .venv, whose
# experiment tests import reflexstance from the source tree; there this file skips itself.
# Versions pinned by the suite's requirements (fmpy 0.3.32: the stepping rules copied).
# Cost: 66-83 s from no .venv-native (mostly installing numpy, scipy, matplotlib, fmpy), 7 s
# with it kept; the 38 tests take about 10 s (test_native_experiments runs experiments and
# sweep rows through both paths; test_doors one push through every door).
echo "== the native Python module (pip install of the wheel) against the packed FMU"
if [[ ! -x .venv-native/bin/python ]]; then
    python3 -m venv .venv-native
fi
wheel=$(ls target/wheels/reflexstance-*-cp310-abi3-manylinux*_x86_64.whl | tail -n 1)
PATH=/usr/local/bin:/usr/bin:/bin .venv-native/bin/python -m pip install --quiet --disable-pip-version-check "$wheel" pytest -c tests/python/requirements.txt
# The same version number as an installed one: installed again, the wheel may be newer.
PATH=/usr/local/bin:/usr/bin:/bin .venv-native/bin/python -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheel"
REFLEXSTANCE_FMU="$PWD/target/fmu/ReflexStance.fmu" .venv-native/bin/python -m pytest tests/python/test_native_module.py tests/python/test_native_experiments.py tests/python/test_doors.py -q

# reflexstance.identify: needs the native module and, for its recordings, jitcdde (its
# compiled module is cached in ~/.cache/reflexstance). Cost: see BENCHMARKS.md, "Identification".
echo "== identification (reflexstance.identify) against jitcdde recordings, calibration of its intervals"
.venv-native/bin/python -m pip install --quiet --disable-pip-version-check jitcdde symengine setuptools -c tests/python/requirements.txt
.venv-native/bin/python -m pytest tests/python/test_identify_recovery.py tests/python/test_identify_bad_input.py tests/python/test_identify_stimuli.py tests/python/test_identify_calibration.py -q

# reflexstance.bodies: body FMUs built with pythonfmu on MuJoCo (with myo-sim's MyoLeg) and
# OpenSim, balanced by ReflexAnkle.fmu, in a venv of their own (.venv-bodies, ~0.9 GB: the
# opensim, mujoco and myo-sim wheels); the tests import reflexstance from the source tree.
# Cost (BENCHMARKS.md, "Body FMUs"): the install from an empty venv with pip's cache warm,
# a few seconds with the venv kept; the tests about 2 min.
echo "== body FMUs (MuJoCo, OpenSim, MyoLeg) with ReflexAnkle (.venv-bodies)"
if [[ ! -x .venv-bodies/bin/python ]]; then
    python3 -m venv .venv-bodies
fi
.venv-bodies/bin/python -m pip install --quiet --disable-pip-version-check -r tests/python/requirements-bodies.txt
REFLEXSTANCE_BODIES=1 REFLEXSTANCE_FMU="$PWD/target/fmu/ReflexStance.fmu" .venv-bodies/bin/python -m pytest tests/python/test_bodies_segments.py tests/python/test_bodies_myoleg.py -q

# Tables, progress, Dask and the docs site, in .venv-native (the package as users install it,
# plus pandas, pyarrow, tqdm, dask and the site's tools: tools/docs-requirements.txt). The Dask
# workers are processes of .venv, which has no reflexstance installed: they get it from the
# x86-64 wheel installed above ($wheel; target/wheels/ also holds the aarch64 and Windows ones). test_frames and test_progress also
# ran in .venv above, without pandas and tqdm. Then the site: tools/docs.sh (strict, notebooks run).
echo "== tables, progress, the CLI's JSON and Python, sweeps on Dask from the wheel; the docs site"
.venv-native/bin/python -m pip install --quiet --disable-pip-version-check -r tools/docs-requirements.txt
REFLEXSTANCE_FMU="$PWD/target/fmu/ReflexStance.fmu" REFLEXSTANCE_WORKER_PYTHON="$PWD/.venv/bin/python" REFLEXSTANCE_WHEEL="$PWD/$wheel" \
    .venv-native/bin/python -m pytest tests/python/test_native_summaries.py tests/python/test_frames.py \
    tests/python/test_progress.py tests/python/test_cli_json_agrees.py tests/python/test_sweep_dask.py \
    tests/python/test_readme_examples.py -q
bash tools/docs.sh
