"""Tune the closed-loop baselines' PI gains on validation seeds, by tracking error.

``python -m train.closed_loop [--calibration FILE] [--episodes 8] [--workers 2]``

``hexapod_env.baselines.ClosedLoopGaitBaseline`` corrects the velocity and yaw rate it asks
of a calibrated gait by a PI law on the observation's leg odometry. Per gait, on the tuning
episodes of the calibration block (``train.seeds.CALIBRATION``: random commands that ask for a
speed, a direction and a yaw rate together), the velocity gains (``VELOCITY_GAINS``, yaw gains
0) are chosen by the tracking cost of ``train.calibrate.tracking_cost``, then the yaw gains
(``YAW_GAINS``) with the chosen velocity gains; the estimate's filter is ``FILTER_S``. The
chosen gains and every candidate's cost go into the calibration file's ``closed_loop`` block
(the calibration's other entries are kept). ``python -m train.calibrate`` runs this tuning as
its last stage, so the committed calibration always carries gains fitted to its own tables;
this command re-tunes the gains alone.
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path
from typing import Any

from hexapod_env.baselines import CALIBRATION_FILE, GAITS
from train import seeds
from train.calibrate import episode_job, tracking_cost

#: Candidate (kp, ki [1/s]) of the velocity correction.
VELOCITY_GAINS = tuple(itertools.product((0.0, 0.5, 1.0), (0.0, 1.0, 2.0)))
#: Candidate (kp, ki [1/s]) of the yaw-rate correction.
YAW_GAINS = tuple(itertools.product((0.0, 0.5, 1.0), (0.0, 1.0, 2.0)))
#: Time constant of the estimate's low-pass filter [s].
FILTER_S = 0.2


def gains(velocity: tuple[float, float], yaw: tuple[float, float]) -> dict[str, float]:
    return {
        "kp_velocity": velocity[0],
        "ki_velocity": velocity[1],
        "kp_yaw": yaw[0],
        "ki_yaw": yaw[1],
        "filter_s": FILTER_S,
    }


def tune(
    cal: dict[str, Any], episodes: int, workers: int, env_kwargs: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The ``closed_loop`` block of the calibration ``cal`` (module doc); ``env_kwargs``:
    the tuning episodes' env options (a smoke calibration's shorter episodes)."""
    tune_seeds = seeds.take(seeds.CALIBRATION, episodes)
    pool = mp.get_context("forkserver").Pool(workers)

    def costs(options: dict[str, list[dict[str, float]]]) -> dict[tuple[str, int], float]:
        jobs = []
        for g, cands in options.items():
            for k, gn in enumerate(cands):
                with_gains = dict(cal, closed_loop={g: gn})
                jobs.append(
                    {
                        "name": f"{g}_closed_loop",
                        "tuning": [g, k],
                        "calibration": with_gains,
                        "env_kwargs": dict(env_kwargs or {}),
                        "seeds": tune_seeds,
                    }
                )
        runs = pool.map(episode_job, jobs, chunksize=1)
        return {(r["tuning"][0], r["tuning"][1]): tracking_cost(r) for r in runs}

    t0 = time.monotonic()
    with pool:
        first = costs({g: [gains(v, (0.0, 0.0)) for v in VELOCITY_GAINS] for g in GAITS})
        best_v = {
            g: VELOCITY_GAINS[min(range(len(VELOCITY_GAINS)), key=lambda k: first[(g, k)])]
            for g in GAITS
        }
        second = costs({g: [gains(best_v[g], y) for y in YAW_GAINS] for g in GAITS})
    out: dict[str, Any] = {}
    report: dict[str, Any] = {}
    for g in GAITS:
        k = min(range(len(YAW_GAINS)), key=lambda k: second[(g, k)])
        out[g] = gains(best_v[g], YAW_GAINS[k])
        report[g] = {
            "velocity": {str(v): round(first[(g, i)], 4) for i, v in enumerate(VELOCITY_GAINS)},
            "yaw": {str(y): round(second[(g, i)], 4) for i, y in enumerate(YAW_GAINS)},
        }
    out["fit"] = {
        "seeds": [tune_seeds[0], tune_seeds[-1]],
        "tracking_costs": report,
    }
    print(f"closed-loop gains tuned ({time.monotonic() - t0:.0f} s)", flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m train.closed_loop",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--calibration", type=Path, default=CALIBRATION_FILE)
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args(argv)
    cal = json.loads(a.calibration.read_text())
    cal.pop("closed_loop", None)
    block = tune(cal, a.episodes, a.workers)
    block["command"] = "python -m train.closed_loop " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    cal["closed_loop"] = block
    a.calibration.write_text(json.dumps(cal, indent=1) + "\n")
    print(json.dumps({g: block[g] for g in GAITS}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
