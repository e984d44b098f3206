#!/usr/bin/env bash
# Build costs of the workspace (BENCHMARKS.md, "The workspace"): the FMU's clean build in an
# empty target dir, and `cargo test --no-run` after touching one model file and one FMI file.
#
#   bash benches/workspace_builds.sh
set -euo pipefail
cd "$(dirname "$0")/.."
seconds() { local t0 t1; t0=$(date +%s.%N); "$@" > /dev/null 2>&1; t1=$(date +%s.%N); echo "$t1 - $t0" | bc; }
clean=$(mktemp -d)
/usr/bin/time -f "clean build of the FMU (cargo build --release -p reflex-stance): wall %e s, user %U s, sys %S s" \
    env CARGO_TARGET_DIR="$clean" cargo build --release -q -p reflex-stance
ls -l "$clean/release/libreflex_stance.so"
rm -rf "$clean"
echo "crates in the FMU's dependency tree: $(cargo tree -p reflex-stance -e normal --prefix none | sed 's/ (.*//' | sort -u | wc -l)"
cargo test --release --workspace --no-run -q > /dev/null 2>&1
for file in crates/model/src/rhs.rs src/engine/instance.rs; do
    package=$([[ $file == src/* ]] && echo reflex-stance || echo reflex-model)
    touch "$file"; echo "touch $file; cargo test --release -p $package --no-run: $(seconds cargo test --release -p "$package" --no-run) s"
    touch "$file"; echo "touch $file; cargo test --release --workspace --no-run: $(seconds cargo test --release --workspace --no-run) s"
done
uptime
