#!/usr/bin/env bash
# The leg-loss tables of docs/results.md: the robust_posture preset (train/hyperparams/ppo.yml:
# the robust preset with the posture actions and the damage rule as its teacher after a
# failure), trained with three training seeds; its report on test block 3 (train/seeds.py)
# against the damage rule and the closed-loop baselines, on flat ground, with a leg failing,
# and over the 21 leg-failure cases with the speed each controller retains; the robust
# preset's three policies (ROBUST, trained by scripts/robust.sh) reported again on the same
# episodes; and the paired comparison of the two.
#   bash scripts/posture.sh [OUT] [ROBUST] [STAGE]   # OUT defaults to out/posture, ROBUST to
#                                                    # out/robust; STAGE: all (default), train,
#                                                    # evaluate, evaluate_robust, compare
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/posture}"
ROBUST="${2:-out/robust}"
STAGE="${3:-all}"
BLOCK=3  # the ledger of train/seeds.py
# The committed report this script reproduces on its block (a changed design takes a fresh
# block, BLOCK, of train/seeds.py; the reason is then ignored).
REUSE="a reproduction of results/posture_report (scripts/posture.sh)"
bash scripts/setup.sh
M=(.venv/bin/python -m hexapod_env.manifest)
COMMON=(--scenarios flat leg_failure --episodes 20 --test-block "$BLOCK" --reuse-test-block "$REUSE" --no-grid --no-video)
if [[ "$STAGE" == all || "$STAGE" == train ]]; then
  for s in 0 1 2; do
    .venv/bin/python -m train.train --algo ppo --preset robust_posture --seed "$s" \
      --out "$OUT/ppo_robust_posture_s$s" --no-progress --overwrite
  done
fi
if [[ "$STAGE" == all || "$STAGE" == evaluate ]]; then
  "${M[@]}" begin "$OUT/report" --command "bash scripts/posture.sh $OUT $ROBUST evaluate" --seeds 0 1 2
  .venv/bin/python -m train.evaluate --runs "$OUT"/ppo_robust_posture_s0 "$OUT"/ppo_robust_posture_s1 \
    "$OUT"/ppo_robust_posture_s2 --controllers policy damage_rule rice_closed_loop tetrapod_closed_loop \
    "${COMMON[@]}" --out "$OUT/report"
  "${M[@]}" end "$OUT/report"
fi
if [[ "$STAGE" == all || "$STAGE" == evaluate_robust ]]; then
  "${M[@]}" begin "$OUT/report_robust" --command "bash scripts/posture.sh $OUT $ROBUST evaluate_robust" --seeds 0 1 2
  .venv/bin/python -m train.evaluate --runs "$ROBUST"/ppo_robust_s0 "$ROBUST"/ppo_robust_s1 \
    "$ROBUST"/ppo_robust_s2 --controllers policy "${COMMON[@]}" --out "$OUT/report_robust"
  "${M[@]}" end "$OUT/report_robust"
fi
if [[ "$STAGE" == all || "$STAGE" == compare ]]; then
  .venv/bin/python -m train.compare "$OUT/report/metrics.json" "$OUT/report_robust/metrics.json" \
    --out "$OUT/compare.md"
fi
echo "report: $OUT/report/report.md"
