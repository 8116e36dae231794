#!/usr/bin/env bash
# The gait-selection tables of docs/results.md: the robust PPO preset (train/hyperparams/ppo.yml) and its
# ablation with the gait locked to the tripod (robust_tripod), each trained with three training
# seeds; then each one's multi-seed report on test block 2 (train/seeds.py) against the
# calibrated open-loop baselines, the closed-loop baselines and the oracle in every named
# scenario, with the 21-case leg-failure table; then the paired comparison of the two.
#   bash scripts/robust.sh [OUT] [STAGE]   # OUT defaults to out/robust; STAGE: all (default),
#                                          # train, evaluate, train_tripod, evaluate_tripod, compare
# The reports land in OUT/report/ and OUT/report_tripod/, the comparison in OUT/compare.md.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/robust}"
STAGE="${2:-all}"
BLOCK=2  # the ledger of train/seeds.py
# The committed report this script reproduces on its block (a changed design takes a fresh
# block, BLOCK, of train/seeds.py; the reason is then ignored).
REUSE="a reproduction of results/robust_report (scripts/robust.sh)"
bash scripts/setup.sh
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
  VIDEO=()
else
  VIDEO=(--no-video)
fi
M=(.venv/bin/python -m hexapod_env.manifest)
if [[ "$STAGE" == all || "$STAGE" == train ]]; then
  for s in 0 1 2; do
    .venv/bin/python -m train.train --algo ppo --preset robust --seed "$s" --out "$OUT/ppo_robust_s$s" --no-progress --overwrite
  done
fi
if [[ "$STAGE" == all || "$STAGE" == train_tripod ]]; then
  for s in 0 1 2; do
    .venv/bin/python -m train.train --algo ppo --preset robust_tripod --seed "$s" --out "$OUT/ppo_robust_tripod_s$s" --no-progress --overwrite
  done
fi
if [[ "$STAGE" == all || "$STAGE" == evaluate ]]; then
  "${M[@]}" begin "$OUT/report" --command "bash scripts/robust.sh $OUT evaluate" --seeds 0 1 2
  .venv/bin/python -m train.evaluate --runs "$OUT"/ppo_robust_s0 "$OUT"/ppo_robust_s1 "$OUT"/ppo_robust_s2 \
    --scenarios all --episodes 20 --test-block "$BLOCK" --reuse-test-block "$REUSE" --out "$OUT/report" "${VIDEO[@]}"
  "${M[@]}" end "$OUT/report"
fi
if [[ "$STAGE" == all || "$STAGE" == evaluate_tripod ]]; then
  "${M[@]}" begin "$OUT/report_tripod" --command "bash scripts/robust.sh $OUT evaluate_tripod" --seeds 0 1 2
  .venv/bin/python -m train.evaluate --runs "$OUT"/ppo_robust_tripod_s0 "$OUT"/ppo_robust_tripod_s1 "$OUT"/ppo_robust_tripod_s2 \
    --scenarios all --episodes 20 --test-block "$BLOCK" --reuse-test-block "$REUSE" --controllers policy warm_start \
    --out "$OUT/report_tripod" --no-video
  "${M[@]}" end "$OUT/report_tripod"
fi
if [[ "$STAGE" == all || "$STAGE" == compare ]]; then
  .venv/bin/python -m train.compare "$OUT/report/metrics.json" "$OUT/report_tripod/metrics.json" \
    --out "$OUT/compare.md"
fi
echo "report: $OUT/report/report.md"
