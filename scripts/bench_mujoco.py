"""MuJoCo's own step rate on this project's robot against Gymnasium's Ant, in one run: how
many simulated seconds one core computes per wall-clock second, with nothing of the project
but the model (no controller, no servo model, no Python per step).

    .venv/bin/python scripts/bench_mujoco.py [--rounds 7] [--seconds 2] [--out results/bench_mujoco]
    .venv/bin/python scripts/bench_mujoco.py --smoke --out DIR

Models, each at its own physics step and also at the other's:

- ``mjcf/scene.xml`` (the hexapod on flat ground; the default step and the 2 ms reference;
  and, to show where its step's time goes, at the default step without its joints' gear
  friction, ``frictionloss``, whose 18 dof-friction rows the constraint solver handles
  beside the contacts at every step: a diagnosis, not a model the env offers);
- Gymnasium's ``ant.xml`` (the Ant-v5 model: RK4, a 10 ms step, five steps per env step),
  and the same model at this project's default step with this project's integrator.

Each starts standing (the hexapod at the env's reset state, its set-points the stance; the
Ant at its ``init_qpos``), then follows smooth set-points: every actuator a sine of 1 Hz at a
phase of its own, of 0.2 of its control range about its start. A round steps each
configuration in turn by ``--seconds`` of simulated time, single-threaded
(``mujoco.mj_step`` in a loop, ``mujoco.rollout`` with one thread), so that a slow spell of the
machine hits every configuration; the table gives the median over ``--rounds`` rounds of the
simulated seconds per wall-clock second, the physics steps per second and the mean number of
contacts.

Writes ``OUT/bench_mujoco.json``, ``OUT/bench_mujoco.md`` and ``OUT/manifest.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from hexapod_env.manifest import Manifest  # noqa: E402

#: The set-points' sine: its frequency [Hz] and its amplitude (a share of the control range).
SINE_HZ = 1.0
SINE_SHARE = 0.2


@dataclass
class Config:
    name: str
    model: mujoco.MjModel
    qpos0: np.ndarray
    ctrl0: np.ndarray


def ant_xml() -> Path:
    import gymnasium

    return Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "ant.xml"


def hexapod_start() -> tuple[np.ndarray, np.ndarray]:
    """The env's reset state and stance set-points (the default spec)."""
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    env = HexapodCPGEnv()
    env.reset(seed=0)
    d = env.batch.data(0)
    qpos, ctrl = d.qpos.copy(), d.ctrl.copy()
    env.close()
    return qpos, ctrl


def configs() -> list[Config]:
    from hexapod_env.core import BatchEngine

    default_dt = float(BatchEngine.defaults()["physics_dt_s"])
    qpos, ctrl = hexapod_start()
    out = []
    for dt, tag in ((default_dt, "default step"), (0.002, "2 ms reference")):
        m = mujoco.MjModel.from_xml_path(str(ROOT / "mjcf" / "scene.xml"))
        m.opt.timestep = dt
        out.append(Config(f"hexapod ({tag})", m, qpos, ctrl))
    # A diagnosis, not an option of the env: the gear friction's 18 dof-friction rows join
    # the contacts in the constraint solver at every step.
    bare = mujoco.MjModel.from_xml_path(str(ROOT / "mjcf" / "scene.xml"))
    bare.opt.timestep = default_dt
    bare.dof_frictionloss[:] = 0.0
    out.append(Config("hexapod (default step), no frictionloss", bare, qpos, ctrl))
    ant = mujoco.MjModel.from_xml_path(str(ant_xml()))
    init = np.array(ant.numeric("init_qpos").data)
    out.append(Config("Gymnasium Ant (RK4, 10 ms)", ant, init, np.zeros(ant.nu)))
    fast = mujoco.MjModel.from_xml_path(str(ant_xml()))
    fast.opt.timestep = default_dt
    fast.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    out.append(
        Config(f"Ant at {default_dt * 1e3:g} ms, implicitfast", fast, init, np.zeros(ant.nu))
    )
    return out


def controls(c: Config, steps: int) -> np.ndarray:
    """The set-points of ``steps`` physics steps from the start (module doc)."""
    lo, hi = c.model.actuator_ctrlrange[:, 0], c.model.actuator_ctrlrange[:, 1]
    amp = SINE_SHARE * (hi - lo) / 2
    phase = np.linspace(0, 2 * np.pi, c.model.nu, endpoint=False)
    t = np.arange(steps)[:, None] * c.model.opt.timestep
    ctrl = c.ctrl0 + amp * np.sin(2 * np.pi * SINE_HZ * t + phase)
    return np.clip(ctrl, lo, hi)[None]


def state0(c: Config) -> np.ndarray:
    d = mujoco.MjData(c.model)
    d.qpos[:] = c.qpos0
    d.ctrl[:] = c.ctrl0
    mujoco.mj_forward(c.model, d)
    size = mujoco.mj_stateSize(c.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    s = np.empty(size)
    mujoco.mj_getState(c.model, d, s, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    return s[None]


def measure(cs: list[Config], seconds: float, rounds: int) -> list[dict[str, Any]]:
    prepared = []
    for c in cs:
        steps = max(int(round(seconds / c.model.opt.timestep)), 1)
        prepared.append((c, steps, state0(c), controls(c, steps), mujoco.MjData(c.model)))
    rates: dict[str, list[float]] = {c.name: [] for c in cs}
    contacts: dict[str, float] = {}
    with rollout.Rollout(nthread=0) as r:
        for k in range(rounds + 1):  # the first round warms up and is not counted
            for c, steps, s0, ctrl, d in prepared:
                t = time.perf_counter()
                state, _ = r.rollout(c.model, d, s0, ctrl, nstep=steps)
                wall = time.perf_counter() - t
                if k:
                    rates[c.name].append(steps * c.model.opt.timestep / wall)
                if c.name not in contacts:
                    contacts[c.name] = mean_contacts(c, state[0])
    rows = []
    for c, steps, *_ in prepared:
        sim_per_wall = float(np.median(rates[c.name]))
        rows.append(
            {
                "name": c.name,
                "timestep_s": c.model.opt.timestep,
                "integrator": mujoco.mjtIntegrator(c.model.opt.integrator).name,
                "nv": c.model.nv,
                "nu": c.model.nu,
                "ngeom": c.model.ngeom,
                "steps_per_round": steps,
                "mean_contacts": contacts[c.name],
                "sim_s_per_wall_s": sim_per_wall,
                "steps_per_s": sim_per_wall / c.model.opt.timestep,
                "rounds": rates[c.name],
            }
        )
    return rows


def mean_contacts(c: Config, states: np.ndarray) -> float:
    """The mean contact count over every tenth recorded state."""
    d = mujoco.MjData(c.model)
    n = []
    for s in states[::10]:
        mujoco.mj_setState(c.model, d, s, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_forward(c.model, d)
        n.append(d.ncon)
    return float(np.mean(n))


def markdown(rows: list[dict[str, Any]], command: str) -> str:
    lines = [
        "# MuJoCo's step rate: the hexapod against Gymnasium's Ant",
        "",
        f"`{command}`, one thread (module doc of `scripts/bench_mujoco.py`). Per model: the "
        "median over the rounds of the simulated seconds one core computes per wall-clock "
        "second, and the physics steps per second.",
        "",
        "| model | step | integrator | dofs | actuators | contacts (mean) | "
        "simulated s per wall s | physics steps/s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['timestep_s'] * 1e3:g} ms | {r['integrator'][6:].lower()} | "
            f"{r['nv']} | {r['nu']} | {r['mean_contacts']:.1f} | {r['sim_s_per_wall_s']:.0f} | "
            f"{r['steps_per_s']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--rounds", type=int, default=7)
    p.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per round")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "bench_mujoco")
    p.add_argument("--smoke", action="store_true", help="one round of 0.05 s")
    a = p.parse_args(argv)
    if not 1 <= a.rounds <= 100:
        p.error(f"--rounds = {a.rounds}: allowed 1 ..= 100")
    if not 0.01 <= a.seconds <= 60:
        p.error(f"--seconds = {a.seconds}: allowed 0.01 ..= 60")
    rounds, seconds = (1, 0.05) if a.smoke else (a.rounds, a.seconds)
    manifest = Manifest.start([0], producer="bench_mujoco")
    rows = measure(configs(), seconds, rounds)
    command = " ".join([".venv/bin/python", "scripts/bench_mujoco.py", *sys.argv[1:]])
    text = markdown(rows, command)
    doc = {"mujoco": mujoco.__version__, "rows": rows}
    manifest.publish(a.out, "bench_mujoco", doc, text, indent=1)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
