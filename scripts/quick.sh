#!/usr/bin/env bash
# The quick-preset tables of docs/results.md: the quick PPO preset (train/hyperparams/ppo.yml) and its
# ablation with the gait locked to the tripod (quick_tripod), each trained with three training
# seeds; their reports on test block 1 (train/seeds.py) against the calibrated open-loop
# baselines, the closed-loop baselines and the oracle (tracking over the command grid and in
# the default scenarios, cost of transport, the leg-failure table, return); then the paired
# comparison of the two designs: what gait selection adds.
#   bash scripts/quick.sh [OUT] [STAGE]   # OUT defaults to out/quick; STAGE: all (default),
#                                         # train, evaluate, train_tripod, evaluate_tripod, compare
# About 80 minutes on 2 cores (each training about 8, each report about 20). Each stage writes a manifest (hexapod_env.manifest) beside its
# outputs.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/quick}"
STAGE="${2:-all}"
BLOCK=1
# The committed report this script reproduces on its block (a changed design takes a fresh
# block, BLOCK, of train/seeds.py; the reason is then ignored).
REUSE="a reproduction of results/quick_preset (scripts/quick.sh)"
bash scripts/setup.sh
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
fi
M=(.venv/bin/python -m hexapod_env.manifest)
if [[ "$STAGE" == all || "$STAGE" == train ]]; then
  for s in 0 1 2; do
    .venv/bin/python -m train.train --algo ppo --preset quick --seed "$s" --out "$OUT/ppo_quick_s$s" --no-progress --overwrite
  done
fi
if [[ "$STAGE" == all || "$STAGE" == evaluate ]]; then
  "${M[@]}" begin "$OUT/report" --command "bash scripts/quick.sh $OUT evaluate" --seeds 0 1 2
  .venv/bin/python -m train.evaluate --runs "$OUT"/ppo_quick_s0 "$OUT"/ppo_quick_s1 "$OUT"/ppo_quick_s2 \
    --episodes 20 --test-block "$BLOCK" --reuse-test-block "$REUSE" --out "$OUT/report" --no-video
  "${M[@]}" end "$OUT/report"
fi
if [[ "$STAGE" == all || "$STAGE" == train_tripod ]]; then
  for s in 0 1 2; do
    .venv/bin/python -m train.train --algo ppo --preset quick_tripod --seed "$s" --out "$OUT/ppo_quick_tripod_s$s" --no-progress --overwrite
  done
fi
if [[ "$STAGE" == all || "$STAGE" == evaluate_tripod ]]; then
  "${M[@]}" begin "$OUT/report_tripod" --command "bash scripts/quick.sh $OUT evaluate_tripod" --seeds 0 1 2
  .venv/bin/python -m train.evaluate --runs "$OUT"/ppo_quick_tripod_s0 "$OUT"/ppo_quick_tripod_s1 "$OUT"/ppo_quick_tripod_s2 \
    --episodes 20 --test-block "$BLOCK" --reuse-test-block "$REUSE" --controllers policy warm_start --out "$OUT/report_tripod" --no-video \
    --no-recovery  # the quick preset never trains with a failed leg: the ablation compares tracking
  "${M[@]}" end "$OUT/report_tripod"
fi
if [[ "$STAGE" == all || "$STAGE" == compare ]]; then
  .venv/bin/python -m train.compare "$OUT/report/metrics.json" "$OUT/report_tripod/metrics.json" \
    --out "$OUT/compare.md"
fi
echo "reports: $OUT/report/report.md, $OUT/report_tripod/report.md, $OUT/compare.md"
