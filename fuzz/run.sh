#!/usr/bin/env bash
# Fuzzes the FMU for a bounded time per target: fmi2DeSerializeFMUstate and
# fmi3DeserializeFMUState, fmi2Instantiate
# strings with fmi2SetReal/GetReal value references, and xml_escape (model description).
#
#   fuzz/run.sh [SECONDS_PER_TARGET]   (default 60)
#
# With a nightly toolchain and cargo-fuzz installed: libFuzzer (coverage-guided, with
# AddressSanitizer), corpus in fuzz/corpus/TARGET, findings in fuzz/artifacts/TARGET.
# Otherwise (a fresh CI machine has only the stable toolchain): the stable random driver
# examples/fuzz_stable.rs on the same properties. FUZZ_ENGINE=stable forces the latter.
# Exit status non-zero if any target found a failing input. Findings, once fixed, go to
# fuzz/regressions/TARGET/, which `cargo test --test fuzz_regressions` replays.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
targets=(deserialize_state instantiate_and_set xml_escape deserialize_state3)

engine="${FUZZ_ENGINE:-}"
if [[ -z "$engine" ]]; then
    if cargo +nightly --version >/dev/null 2>&1 && cargo fuzz --version >/dev/null 2>&1; then
        engine=libfuzzer
    else
        engine=stable
    fi
fi
echo "== fuzzing with $engine, ${seconds} s per target"

if [[ "$engine" == stable ]]; then
    cargo run --release --quiet -p reflex-stance --example fuzz_stable -- all "$seconds"
    exit $?
fi

# Start corpus: the built-in seeds (real serialized states etc.) plus what earlier runs kept.
cargo run --release --quiet -p reflex-stance --example fuzz_stable -- --seeds fuzz/corpus
status=0
for target in "${targets[@]}"; do
    mkdir -p "fuzz/corpus/$target" "fuzz/artifacts/$target"
    # -timeout: one input taking longer than 30 s is a finding (never an endless step; one
    # fmi2DoStep is bounded by the integrator's max_steps, up to ~9 s, see RELIABILITY.md).
    (cd fuzz && cargo +nightly fuzz run -O "$target" "corpus/$target" -- \
        -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 -max_len=65536 \
        -print_final_stats=1 2>"artifacts/$target/log.txt") || status=1
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb|Done|ERROR|SUMMARY" "fuzz/artifacts/$target/log.txt" | sed "s/^/$target: /" || true
done
exit $status
