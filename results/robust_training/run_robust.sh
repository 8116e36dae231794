#!/usr/bin/env bash
# Trains the robust preset for training seeds 0, 1, 2, one after the other.
set -euo pipefail
cd "$(dirname "$0")"
for s in 0 1 2; do
  /work/main/.venv/bin/python -m train.train --algo ppo --preset robust --seed "$s" --out "runs/ppo_robust_s$s" --no-progress
done
