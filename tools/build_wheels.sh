#!/usr/bin/env bash
# Builds the Python package's binary wheels (reflexstance with its native module
# reflexstance._native, abi3: one wheel for CPython >= 3.10) into target/wheels/:
#   bash tools/build_wheels.sh                   x86-64 Linux, manylinux2014 (glibc 2.17)
#   bash tools/build_wheels.sh aarch64-unknown-linux-gnu x86_64-pc-windows-gnu   others
# maturin, zig (linking for glibc 2.17 and aarch64) and auditwheel are installed the first
# time into the tools venv that `pack --portable` and `pack --all-platforms` use
# ($REFLEXSTANCE_TOOLS_DIR, else ~/.cache/reflexstance/zigbuild). The Windows wheel links with
# mingw-w64 (apt-get install gcc-mingw-w64-x86-64), as the FMU's DLL does.
set -euo pipefail
cd "$(dirname "$0")/.."
TOOLS="${REFLEXSTANCE_TOOLS_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/reflexstance/zigbuild}"
PINNED=(ziglang==0.17.1 maturin==1.16.0 auditwheel==6.8.2)
if ! "$TOOLS/bin/maturin" --version >/dev/null 2>&1 || ! "$TOOLS/bin/auditwheel" --version >/dev/null 2>&1; then
    echo "installing ${PINNED[*]} into $TOOLS (once)"
    [[ -x "$TOOLS/bin/python" ]] || python3 -m venv "$TOOLS"
    "$TOOLS/bin/python" -m pip install --quiet --disable-pip-version-check "${PINNED[@]}"
fi
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(x86_64-unknown-linux-gnu)
for target in "${targets[@]}"; do
    rustc --print target-libdir --target "$target" >/dev/null 2>&1 && ls "$(rustc --print target-libdir --target "$target")"/libstd-* >/dev/null 2>&1 \
        || { echo "installing the Rust standard library for $target (once): rustup target add $target"; rustup target add "$target"; }
    case "$target" in
        *-linux-gnu) flags=(--zig --compatibility manylinux2014) ;;
        # No Windows Python here to link against: pyo3 writes the stable ABI's python3.dll
        # import library itself (its generate-import-lib feature, with mingw-w64's dlltool).
        *-windows-gnu) flags=(--features pyo3/generate-import-lib) ;;
        *) flags=() ;;
    esac
    # maturin runs zig as `python -m ziglang`: the tools venv first on PATH. Its own target
    # directory: maturin's environment for cargo differs from cargo-zigbuild's and from a
    # plain `cargo build`, and in a shared one each would rebuild every crate after the other.
    (cd python && PATH="$TOOLS/bin:$PATH" CARGO_TARGET_DIR=../target/wheel-build "$TOOLS/bin/maturin" build --release --quiet \
        --target "$target" "${flags[@]}" --out ../target/wheels)
done
