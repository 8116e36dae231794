#!/usr/bin/env bash
# Regenerates the committed figures by target, or smoke-tests every producer (scripts/reproduce.py;
# the registry is results/producers.toml):
#   bash scripts/reproduce.sh --list            # targets, producers, minutes on 2 cores
#   bash scripts/reproduce.sh measure soak      # regenerate those targets into results/
#   bash scripts/reproduce.sh --smoke           # every producer at a tiny size (the test command)
# HEXAPOD_SKIP_SETUP=1 uses .venv and the build as they are; --list does so once .venv exists.
set -euo pipefail
cd "$(dirname "$0")/.."
skip="${HEXAPOD_SKIP_SETUP:-0}"
if [ "${1:-}" = --list ] && [ -x .venv/bin/python ]; then
  skip=1
fi
if [ "$skip" != 1 ]; then
  bash scripts/setup.sh
  cargo build --release --quiet -p hexapod-cli
fi
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
fi
exec .venv/bin/python scripts/reproduce.py "$@"
