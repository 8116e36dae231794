"""The three disjoint seed ranges of the project, in one place.

- ``TRAINING``, 0 … 9 999: a run's ``--seed`` and its training envs (``seed`` …
  ``seed + n_envs − 1``);
- ``VALIDATION``, 20 000 … 29 999: everything that selects or tunes: the evaluations during
  training (the "best" model), the calibration of the fixed baselines, the speed rule's
  thresholds, the oracle's gait per scenario, hyperparameter tuning;
- ``TEST``, 10 000 … 19 999: the report (``train.evaluate``) only; nothing is tuned or
  selected on them.

An episode reset with seed ``s`` samples its commands, terrain and randomisation from ``s``
alone, so two controllers reset with the same seed meet the same episode. The validation
range is split into blocks, one per purpose, so that a selection never reuses the episodes
another selection was made on (``EVAL_DURING_TRAINING``, ``CALIBRATION``, ``ORACLE``).
"""

from __future__ import annotations

TRAINING = range(0, 10_000)
TEST = range(10_000, 20_000)
VALIDATION = range(20_000, 30_000)

#: Validation block: the episodes of the evaluations during training (model selection).
EVAL_DURING_TRAINING = range(20_000, 21_000)
#: Validation block: the episodes that check and tune the baselines' calibration.
CALIBRATION = range(21_000, 22_000)
#: Validation block: the episodes on which the oracle picks its gait per scenario.
ORACLE = range(22_000, 23_000)


class SeedError(ValueError):
    """A seed outside the range its purpose allows."""


def take(block: range, n: int) -> list[int]:
    """The first ``n`` seeds of ``block``; refuses more than the block holds."""
    if not 0 <= n <= len(block):
        raise SeedError(f"{n} seeds asked of a block of {len(block)} ({block.start} …)")
    return list(block[:n])


def check_training_seed(seed: int, n_envs: int = 1) -> None:
    """A run's seed: its training envs ``seed`` … ``seed + n_envs − 1`` lie in ``TRAINING``."""
    if seed not in TRAINING or seed + n_envs - 1 not in TRAINING:
        raise SeedError(
            f"seed = {seed} with {n_envs} envs: training seeds are "
            f"{TRAINING.start} ..= {TRAINING.stop - 1} (train/seeds.py)"
        )


def disjoint() -> bool:
    """True when the three ranges share no seed (tested)."""
    sets = [set(TRAINING), set(VALIDATION), set(TEST)]
    return all(not (a & b) for i, a in enumerate(sets) for b in sets[i + 1 :])
