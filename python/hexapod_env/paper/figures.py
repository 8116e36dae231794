"""The paper's figures (Fig. 6, 8, 9, 10–12) from the core with the paper's parameters, and
the foot-slip figure of eq. (23)'s stance profiles."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

from hexapod_env.core import Controller, CpgNetwork  # noqa: E402
from hexapod_env.paper.measures import GAITS  # noqa: E402

LEGS = range(6)
Array = npt.NDArray[np.float64]


def _lanes(ax: plt.Axes, t: Array, y: Array, label: str, switch: Sequence[float] = ()) -> None:
    for i in LEGS:
        ax.plot(t, y[:, i], lw=1.2, label=f"{label} {i + 1}")
    for s in switch:
        ax.axvline(s, color="k", ls="--", lw=0.8)
    ax.grid(alpha=0.3)


def fig06(out: Path) -> None:
    """Fig. 6: outputs, z and u of legs 1–3 in rice gait at ν = 3 Hz."""
    ctl = Controller()
    ctl.set_command(gait="rice", step_size=0.05, step_height=0.03, frequency=3.0)
    dt, n = 0.001, 3000
    r, z, u, t = [], [], [], []
    neutral = np.array([ctl.geometry.neutral_foot(i) for i in LEGS])
    for _ in range(n):
        o = ctl.step(dt)
        d = o["foot_positions"] - neutral
        r.append(ctl.output)
        z.append(d[:, 2])
        u.append(d[:, 0])
        t.append(o["time"])
    keep = np.array(t) >= 2.0
    ta = np.array(t)[keep]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, data, name in zip(axes, (r, z, u), ("r [m]", "z [m]", "u [m]"), strict=True):
        a = np.array(data)[keep]
        for i in range(3):
            ax.plot(ta, a[:, i], label=f"leg {i + 1}")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[0].set_title("Fig. 6: rice gait, ν = 3 Hz, 50 mm steps, 30 mm high (legs 4–6 = 1–3)")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "fig06.png", dpi=110)
    plt.close(fig)


def fig08(out: Path) -> None:
    """Fig. 8: step size 5 → 70 mm and height 10 → 50 mm at once, μa = μc = 3."""
    ctl = Controller(max_step_height_m=0.06)
    ctl.set_command(gait="tripod", step_size=0.005, step_height=0.01, frequency=1.0)
    dt = 0.005
    neutral = ctl.geometry.neutral_foot(0)
    t, r, foot = [], [], []
    for k in range(int(10.0 / dt)):
        if k == int(3.0 / dt):
            ctl.set_command(step_size=0.07, step_height=0.05)
        o = ctl.step(dt)
        t.append(o["time"])
        r.append(ctl.output[0])
        foot.append(o["foot_positions"][0] - neutral)
    f = np.array(foot)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    a1.plot(t, np.array(r) * 1000)
    a1.axvline(3.0, color="k", ls="--", lw=0.8)
    a1.set_xlabel("t [s]")
    a1.set_ylabel("r₁ [mm]")
    a1.set_title("oscillator 1: amplitude and offset change together")
    a1.grid(alpha=0.3)
    sc = a2.scatter(f[:, 0] * 1000, f[:, 2] * 1000, c=t, s=3, cmap="viridis")
    a2.set_xlabel("u along the heading [mm]")
    a2.set_ylabel("z [mm]")
    a2.set_title("foot 1 path (colour: time)")
    a2.set_aspect("equal")
    a2.grid(alpha=0.3)
    fig.colorbar(sc, ax=a2, label="t [s]")
    fig.suptitle("Fig. 8: step size 5 → 70 mm and step height 10 → 50 mm at t = 3 s")
    fig.tight_layout()
    fig.savefig(out / "fig08.png", dpi=110)
    plt.close(fig)


def fig09(out: Path) -> None:
    """Fig. 9: transitions through all gaits while ν changes 2.5 → 7.5 Hz."""
    net = CpgNetwork("wave", 2.5)
    events = [
        (1.0, {"gait": "tetrapod"}),
        (2.0, {"gait": "rice", "frequency": 5.0}),
        (3.0, {"gait": "tripod", "frequency": 7.5}),
        (4.0, {"gait": "wave", "frequency": 5.0}),
    ]
    s = net.simulate(5.0, 0.0005, events=events)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    switches = [e[0] for e in events]
    _lanes(a1, s["t"], s["output"], "osc", switches)
    a1.set_ylabel("r")
    a1.legend(ncol=6, fontsize=8, loc="upper right")
    a1.set_title("Fig. 9: wave → tetrapod → rice → tripod → wave, ν 2.5 → 5 → 7.5 → 5 Hz")
    _lanes(a2, s["t"], s["coupling_term"], "D", switches)
    a2.set_ylabel("D_i (eq. 17)")
    a2.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "fig09.png", dpi=110)
    plt.close(fig)


def _rice_to_tripod(out: Path, name: str, title: str, net: CpgNetwork, at: float) -> None:
    s = net.simulate(8.0, 0.001, events=[(at, {"gait": "tripod"})])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    _lanes(a1, s["t"], s["output"], "osc", [at])
    a1.set_ylabel("r")
    a1.legend(ncol=6, fontsize=8, loc="upper right")
    a1.set_title(title)
    _lanes(a2, s["t"], s["phase_rate"] / math.pi, "θ̇/π", [at])
    a2.axhline(1.0, color="grey", lw=0.6)
    a2.axhline(3.0, color="grey", lw=0.6)
    a2.set_ylabel("θ̇_i / (π·1 Hz)")
    a2.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)


def _perturbed(net: CpgNetwork, amount: float) -> CpgNetwork:
    net.set_phases([p + amount * k for k, p in enumerate(net.phase)])
    return net


def figs10_12(out: Path) -> None:
    """Fig. 10–12: rice → tripod with the modified and the traditional networks."""
    _rice_to_tripod(
        out,
        "fig10.png",
        "Fig. 10: modified CPG (α = 15), rice → tripod at t = 4.1 s, ν = 1 Hz",
        CpgNetwork("rice", 1.0),
        4.1,
    )
    for name, lam in (("fig11.png", 15.0), ("fig12.png", 5.0)):
        net = _perturbed(CpgNetwork("rice", 1.0, variant="traditional", coupling=lam), 1e-3)
        _rice_to_tripod(
            out,
            name,
            f"Fig. {name[3:5]}: traditional CPG (λ = {lam:g}), rice → tripod at t = 4 s, ν = 1 Hz",
            net,
            4.0,
        )


def stance_speed_spread(profile: str, gait: str, seconds: float = 4.0) -> tuple[Array, Array]:
    """Spread (max − min) of the stance feet's speeds at each instant [m/s], after 4 s."""
    ctl = Controller(stance_profile=profile)
    ctl.set_command(gait=gait, step_size=0.05, step_height=0.03, frequency=1.0)
    dt = 0.002
    for _ in range(int(4.0 / dt)):
        prev = ctl.step(dt)
    t, spread = [], []
    for _ in range(int(seconds / dt)):
        o = ctl.step(dt)
        stance = ~(o["swing"] | prev["swing"])
        v = np.linalg.norm(o["foot_positions"] - prev["foot_positions"], axis=1) / dt
        if stance.sum() >= 2:
            t.append(o["time"])
            spread.append(float(v[stance].max() - v[stance].min()))
        prev = o
    return np.array(t), np.array(spread)


def foot_slip(out: Path) -> dict[tuple[str, str], float]:
    """The foot-slip figure; returns the largest spread per (profile, gait) [m/s]."""
    worst: dict[tuple[str, str], float] = {}
    fig, axes = plt.subplots(len(GAITS), 1, figsize=(10, 8), sharex=True)
    for ax, gait in zip(axes, GAITS, strict=True):
        for profile in ("cubic", "linear"):
            t, s = stance_speed_spread(profile, gait)
            worst[(profile, gait)] = float(s.max())
            ax.plot(t, s * 1000, label=f"{profile} stance")
        ax.set_ylabel(f"{gait}\n[mm/s]")
        ax.set_ylim(-10, 250)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[0].set_title(
        "Spread of stance-foot speeds at each instant (kinematic, body frame), 50 mm at 1 Hz"
    )
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "foot_slip.png", dpi=110)
    plt.close(fig)
    return worst
