#!/usr/bin/env bash
# The README's gait-selection table: the robust PPO preset (train/hyperparams/ppo.yml) trained
# with three training seeds, then the multi-seed report on test seeds against the calibrated
# baselines and the oracle in every named scenario, with the 21-case leg-failure table and
# one GIF per controller for the leg-failure scenario.
#   bash scripts/robust.sh [OUT]      # OUT defaults to out/robust; about 2 hours on 2 cores
# The report lands in OUT/report/ (report.md, metrics.json, plots, videos/).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/robust}"
bash scripts/setup.sh
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
  VIDEO=()
else
  VIDEO=(--no-video)
fi
for s in 0 1 2; do
  .venv/bin/python -m train.train --algo ppo --preset robust --seed "$s" --out "$OUT/ppo_robust_s$s" --no-progress
done
.venv/bin/python -m train.evaluate --runs "$OUT"/ppo_robust_s0 "$OUT"/ppo_robust_s1 "$OUT"/ppo_robust_s2 \
  --scenarios all --episodes 20 --out "$OUT/report" "${VIDEO[@]}"
echo "report: $OUT/report/report.md"
