"""``python -m hexapod_env.log_replay LOG [--servo-params F | --config F] [--rerun F.rrd]``:
a telemetry log replayed in MuJoCo (the package's docstring), with a summary of how far the
simulation's present positions are from the robot's."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from hexapod_env.envs.servo_model import servo_params_of_config
from hexapod_env.log_replay import __doc__ as PACKAGE_DOC
from hexapod_env.log_replay import replay_log


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hexapod_env.log_replay", description=PACKAGE_DOC)
    p.add_argument("log", type=Path)
    p.add_argument("--servo-params", type=Path, help="the simulated servo (hexapod_env.sysid)")
    p.add_argument("--config", type=Path, help="a robot config: its sim_servo_params file")
    p.add_argument(
        "--rerun", type=Path, metavar="FILE.rrd", help="also write robot and replay to Rerun"
    )
    a = p.parse_args(argv)
    try:
        params = a.servo_params
        if params is None and a.config is not None:
            params = servo_params_of_config(a.config)
        kw = {} if params is None else {"servo_params": str(params)}
        r = replay_log(a.log, **kw)
        if a.rerun is not None:
            from hexapod_env.view import record_log

            record_log(a.log, a.rerun, sim=True, replayed=r)
    except (OSError, ValueError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    d = np.abs(r["sim_ticks"] - r["robot_ticks"])
    moved = r["base_xyz"][-1, :2] - r["base_xyz"][0, :2]
    print(f"{len(r['t'])} cycles over {r['t'][-1] - r['t'][0]:.2f} s")
    print(f"simulated body moved {np.linalg.norm(moved):.3f} m ({moved[0]:+.3f}, {moved[1]:+.3f})")
    print(
        f"present position, simulation vs robot: median {np.nanmedian(d):.1f} ticks, "
        f"95th percentile {np.nanpercentile(d, 95):.1f} ticks over {np.isfinite(d).sum()} reads"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
