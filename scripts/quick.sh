#!/usr/bin/env bash
# The README's quick-preset table: the quick PPO preset (train/hyperparams/ppo.yml) trained
# with three training seeds, then their report on test block 1 (train/seeds.py) against the
# calibrated open-loop baselines, the closed-loop baselines and the oracle: tracking over the
# command grid and in the default scenarios, cost of transport, the leg-failure table, return.
#   bash scripts/quick.sh [OUT]     # OUT defaults to out/quick; about an hour on 2 cores
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/quick}"
bash scripts/setup.sh
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
fi
for s in 0 1 2; do
  .venv/bin/python -m train.train --algo ppo --preset quick --seed "$s" --out "$OUT/ppo_quick_s$s" --no-progress
done
.venv/bin/python -m train.evaluate --runs "$OUT"/ppo_quick_s0 "$OUT"/ppo_quick_s1 "$OUT"/ppo_quick_s2 \
  --episodes 20 --test-block 1 --out "$OUT/report" --no-video
echo "report: $OUT/report/report.md"
