#!/usr/bin/env bash
# Every figure docs/performance.md quotes (no training), regenerated into results/measure/
# (measure.json with the commit it ran at, the paper's figures and claims.md): about 10
# minutes on this project's 2-core machine after the set-up. Arguments go to
# scripts/measure.py (--out DIR, --skip-sim). HEXAPOD_SKIP_SETUP=1 uses .venv as it is.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${HEXAPOD_SKIP_SETUP:-0}" != 1 ]; then
  bash scripts/setup.sh
fi
cargo build --release --quiet -p hexapod-cli
.venv/bin/python scripts/measure.py "$@"
