"""A sweep's trials: their run folder names, the keys of a trial's config that are not
hyperparameters, and the metrics a trial reports; shared by ``train.sweep`` and its Tune
searcher (``train.sweep_tune``)."""

from __future__ import annotations

from typing import Any

#: What a trial reports.
METRICS = ("best_mean_return", "last_mean_return")


def run_name(algo: str, preset: str, config: dict[str, Any]) -> tuple[str, int]:
    """A trial's run folder name and seed: ``ALGO_PRESET_sSEED``, or ``ALGO_PRESET_tI_sSEED``
    for trial ``I`` of a search."""
    seed = int(config["seed"])
    if "trial_index" in config:  # a search's trial
        return f"{algo}_{preset}_t{int(config['trial_index'])}_s{seed}", seed
    return f"{algo}_{preset}_s{seed}", seed


#: Keys of a trial's config that are not hyperparameters.
TRIAL_KEYS = ("seed", "trial_index")
