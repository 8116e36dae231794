#!/usr/bin/env bash
# The leg-loss tables of docs/results.md: the robust_posture preset (train/hyperparams/ppo.yml:
# the robust preset with the posture actions and the damage rule as its teacher after a
# failure), trained with three training seeds; its report on test block 6 (BLOCK below)
# against the damage rule and the closed-loop baselines, on flat ground, with a leg failing,
# and over the 21 leg-failure cases with the speed each controller retains; the robust
# preset's three policies (ROBUST, trained by scripts/robust.sh) reported again on the same
# episodes; and the paired comparison of the two.
#   bash scripts/posture.sh [OUT] [ROBUST] [STAGE]   # OUT defaults to out/posture, ROBUST to
#                                                    # out/robust; STAGE: all (default), train,
#                                                    # evaluate, evaluate_robust, compare, smoke
#   bash scripts/posture.sh OUT smoke                # the same as OUT OUT/robust smoke
# Each report's manifest (hexapod_env.manifest) is for the producer posture_report of
# results/producers.toml.
# STAGE smoke runs every stage at a tiny size into OUT, for the test command: one training seed
# of robust_posture and one of robust (into OUT/robust: ROBUST is then always OUT/robust) for
# a few hundred env steps (TINY), their `train.evaluate --smoke` reports (on validation seeds,
# outside the ledger of test blocks) and the comparison, with a manifest in OUT too.
# HEXAPOD_SKIP_SETUP=1 uses .venv as it is (no scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/posture}"
ROBUST="${2:-out/robust}"
STAGE="${3:-all}"
if [[ $# -eq 2 && "$ROBUST" == smoke ]]; then
  STAGE=smoke
fi
# The test block (train/seeds.py; the ledger of used blocks is train/test_blocks.toml): 6,
# the block of the next report of this design (the 2.5 ms physics step; block 3 served
# the design before). Once a report on it is committed (and the block is in the ledger), a
# rerun is declared a reuse; a changed design takes a fresh block,
# `BLOCK=N bash scripts/posture.sh`, and is then no reuse.
BLOCK="${BLOCK:-6}"
REUSE=()
if [ "$BLOCK" = 6 ]; then
  REUSE=(--reuse-test-block "a reproduction of results/posture_report (scripts/posture.sh)")
fi
if [ "${HEXAPOD_SKIP_SETUP:-0}" != 1 ]; then
  bash scripts/setup.sh
fi
M=(.venv/bin/python -m hexapod_env.manifest)
P=(--producer posture_report)
SEEDS=(0 1 2)
TINY=()   # extra training options (the smoke's)
SMOKE=()  # extra report options (the smoke's)
if [[ "$STAGE" == smoke ]]; then
  ROBUST="$OUT/robust"
  SEEDS=(0)
  TINY=(--timesteps 256 --set n_envs=1 --set n_steps=128 --set batch_size=64 --set n_epochs=1
    --set warm_start.steps=64 --set warm_start.epochs=1 --set warm_start.dagger_epochs=1
    --set eval_freq=256 --set eval_episodes=1 --set checkpoint_freq=256
    --set env_kwargs.max_episode_s=2.0)
  SMOKE=(--smoke)
  "${M[@]}" begin "$OUT" "${P[@]}" --command "bash scripts/posture.sh $OUT smoke" --seeds "${SEEDS[@]}"
fi
COMMON=(--scenarios flat leg_failure --episodes 20 --test-block "$BLOCK" "${REUSE[@]}" --no-grid --no-video "${SMOKE[@]}")
# Whether stage $1 runs; the command a manifest records for it.
runs() { [[ "$STAGE" == all || "$STAGE" == smoke || "$STAGE" == "$1" ]]; }
command_of() {
  if [[ "$STAGE" == smoke ]]; then
    echo "bash scripts/posture.sh $OUT smoke"
  else
    echo "bash scripts/posture.sh $OUT $ROBUST $1"
  fi
}
RUNS=() RUNS_ROBUST=()
for s in "${SEEDS[@]}"; do
  RUNS+=("$OUT/ppo_robust_posture_s$s")
  RUNS_ROBUST+=("$ROBUST/ppo_robust_s$s")
done
if runs train; then
  for s in "${SEEDS[@]}"; do
    .venv/bin/python -m train.train --algo ppo --preset robust_posture --seed "$s" \
      --out "$OUT/ppo_robust_posture_s$s" --no-progress --overwrite "${TINY[@]}"
  done
fi
if [[ "$STAGE" == smoke ]]; then  # the robust runs scripts/robust.sh trains, here tiny
  for s in "${SEEDS[@]}"; do
    .venv/bin/python -m train.train --algo ppo --preset robust --seed "$s" \
      --out "$ROBUST/ppo_robust_s$s" --no-progress --overwrite "${TINY[@]}"
  done
fi
if runs evaluate; then
  "${M[@]}" begin "$OUT/report" "${P[@]}" --command "$(command_of evaluate)" --seeds "${SEEDS[@]}"
  .venv/bin/python -m train.evaluate --runs "${RUNS[@]}" --controllers policy damage_rule rice_closed_loop tetrapod_closed_loop \
    "${COMMON[@]}" --out "$OUT/report"
  "${M[@]}" end "$OUT/report"
fi
if runs evaluate_robust; then
  "${M[@]}" begin "$OUT/report_robust" "${P[@]}" --command "$(command_of evaluate_robust)" --seeds "${SEEDS[@]}"
  .venv/bin/python -m train.evaluate --runs "${RUNS_ROBUST[@]}" --controllers policy "${COMMON[@]}" --out "$OUT/report_robust"
  "${M[@]}" end "$OUT/report_robust"
fi
if runs compare; then
  .venv/bin/python -m train.compare "$OUT/report/metrics.json" "$OUT/report_robust/metrics.json" \
    --out "$OUT/compare.md"
fi
if [[ "$STAGE" == smoke ]]; then
  "${M[@]}" end "$OUT"
fi
echo "report: $OUT/report/report.md"
