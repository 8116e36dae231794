#!/usr/bin/env bash
# The main job on the embedded default (simulation only, no robot). Until the MuJoCo
# environment exists it is the core demo: the paper's Fig. 10 run through the whole
# controller, and the transition table of the CPG network, written to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out}"
cargo run --release --quiet -p hexapod-core --example demo -- "$OUT"
