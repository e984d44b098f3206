#!/usr/bin/env bash
# Memory of one instance and a 1-hour simulated run at 1 ms steps (3.6 million
# fmi2DoStep calls, the input changing at every one) that must keep RSS and the delay
# history flat. About 1-2 minutes; kept out of the default suite.
#
#   tests/memory/run.sh [SIMULATED_SECONDS (3600)] [STEP (0.001)]
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo run --release --quiet -p reflex-stance --example memory_soak -- "${1:-3600}" "${2:-0.001}"
