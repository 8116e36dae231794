"""Behaviour cloning of a fixed CPG baseline before reinforcement learning.

A fresh policy walks badly for hundreds of thousands of steps; the baselines of
``hexapod_env.baselines`` already walk. The warm start runs the baseline in the training
envs with Gaussian noise on the executed action (so the data also covers states the
baseline itself would not visit), then fits the policy's mean action to the baseline's
action on those states (mean squared error) and, for PPO, the value function to the
discounted returns of the (normalised) rewards. RL then starts from the baseline and has
to improve on it. The same pass warms up VecNormalize's statistics.

With ``after_failure`` the expert is a teacher that knows which legs have lost torque
(``HexapodBatch.legs_out``, which the policy never sees): ``baseline`` while every leg
works, the calibrated baseline ``after_failure`` from the moment one does not
(``damage_rule``: the damage rule's adaptation of it to the lost legs, four-leg gait and
posture, ``hexapod_env.baselines.DamageTeacher``). The policy
cloned from it has only the sensed observation, so it must tell a failed leg from its
servos' loads and positions to switch gait when the teacher does.

Cloning alone trains the policy on the states the teacher visits; a student that reacts
late to a failure then meets states the teacher never showed it. ``dagger_rounds`` adds
DAgger rounds (Ross et al., 2011): the cloned policy walks the training envs itself (with
the same action noise), the teacher labels every observation it met, and the policy is
refitted on everything gathered so far.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.baselines import BASELINES, DAMAGE_RULE, DamageTeacher, make_baseline
from hexapod_env.envs.cpg_env import HexapodCPGEnv

__all__ = ["BASELINES", "DAMAGE_TEACHER", "make_baseline", "warm_start"]

#: The ``after_failure`` teacher that knows the lost legs and adapts the calibrated gait to
#: them as the damage rule does (``hexapod_env.baselines.DamageTeacher``).
DAMAGE_TEACHER = "damage_rule"


def _returns(rewards: npt.NDArray[np.float64], dones: npt.NDArray[np.bool_], gamma: float) -> Any:
    out = np.zeros_like(rewards)
    acc = np.zeros(rewards.shape[1])
    for t in range(rewards.shape[0] - 1, -1, -1):
        acc = rewards[t] + gamma * acc * (~dones[t])
        out[t] = acc
    return out


def _legs_out(venv: Any) -> Any:
    """The ``legs_out`` of the native vector env under ``venv``'s wrappers."""
    v = venv
    while not hasattr(v, "legs_out"):
        if hasattr(v, "envs"):  # SB3's DummyVecEnv of single envs
            envs = v.envs
            return lambda: [e.unwrapped.batch.legs_out(0) for e in envs]
        if not hasattr(v, "venv"):
            raise ValueError(
                f"warm_start.after_failure: the training envs ({type(v).__name__}) do not "
                "tell which legs have failed; use the local native vector env"
            )
        v = v.venv
    return v.legs_out


def _label(expert: Any, fallback: Any, obs: Any, lost: Any) -> Any:
    """The teacher's action: the expert's, or with a leg out the fallback's (told which legs
    when it asks, like ``DamageTeacher.predict_for``)."""
    if fallback is None or not lost:
        return expert.predict(obs)[0]
    if hasattr(fallback, "predict_for"):
        return fallback.predict_for(obs, tuple(lost))[0]
    return fallback.predict(obs)[0]


def collect(
    venv: Any,
    expert: Any,
    fallback: Any,
    steps: int,
    noise: float,
    rng: np.random.Generator,
    actor: Any = None,
) -> tuple[list[Any], list[Any], list[Any], list[Any]]:
    """Labels ``steps`` env steps over ``venv``'s envs with the expert (``fallback`` in envs
    with a leg out, if given). The executed action is the label, or with ``actor`` (a
    function of the batch of raw observations) the actor's action, plus Gaussian ``noise``.
    Returns per step the raw observations, the labels, the rewards and the dones."""
    legs_out = _legs_out(venv) if fallback is not None else None
    n = venv.num_envs
    venv.reset()
    raw, targets, rewards, dones = [], [], [], []
    for _ in range(max(1, steps // n)):
        obs = venv.get_original_obs()
        out = legs_out() if legs_out is not None else [()] * n
        target = np.stack(
            [_label(expert, fallback, o, lost) for o, lost in zip(obs, out, strict=True)]
        )
        base = target if actor is None else np.asarray(actor(obs), dtype=np.float64)
        act = np.clip(base + noise * rng.standard_normal(target.shape), -1.0, 1.0)
        raw.append(obs)
        targets.append(target)
        _, reward, done, _ = venv.step(act.astype(np.float32))
        rewards.append(reward)
        dones.append(done)
    return raw, targets, rewards, dones


def _fit(
    model: Any,
    x: Any,
    y: Any,
    g: Any,
    epochs: int,
    learning_rate: float,
    batch_size: int,
    gen: Any,
) -> dict[str, float]:
    """Fits the policy's mean action to ``y`` and, for PPO, its value to ``g``."""
    import torch

    is_ppo = hasattr(model.policy, "predict_values")
    params = list(model.policy.parameters()) if is_ppo else list(model.actor.parameters())
    opt = torch.optim.Adam(params, lr=learning_rate)
    losses = {"action_mse": float("nan"), "value_mse": float("nan")}
    model.policy.set_training_mode(True)
    for _ in range(epochs):
        perm = torch.randperm(x.shape[0], generator=gen)
        for start in range(0, x.shape[0], batch_size):
            idx = perm[start : start + batch_size]
            if is_ppo:
                mean = model.policy.get_distribution(x[idx]).distribution.mean
                value = model.policy.predict_values(x[idx]).squeeze(-1)
                a_loss = torch.mean((mean - y[idx]) ** 2)
                v_loss = torch.mean((value - g[idx]) ** 2)
                loss = a_loss + 0.5 * v_loss
                losses["value_mse"] = v_loss.item()
            else:
                a_loss = torch.mean((model.actor(x[idx], deterministic=True) - y[idx]) ** 2)
                loss = a_loss
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses["action_mse"] = a_loss.item()
    model.policy.set_training_mode(False)
    return losses


def warm_start(
    model: Any,
    venv: Any,
    env_kwargs: dict[str, Any],
    baseline: str,
    steps: int,
    epochs: int,
    noise: float,
    learning_rate: float,
    batch_size: int = 256,
    seed: int = 0,
    after_failure: str | None = None,
    dagger_rounds: int = 0,
    dagger_epochs: int | None = None,
) -> dict[str, float]:
    """Clones ``baseline`` into ``model`` (PPO or SAC), or with ``after_failure`` the
    failure-aware teacher, then runs ``dagger_rounds`` DAgger rounds of ``steps`` env steps
    each, refitting for ``dagger_epochs`` (default ``epochs``) on all the data (module
    doc); returns the final losses and the size of the data set."""
    import torch

    if dagger_rounds < 0:
        raise ValueError(f"warm_start.dagger_rounds: {dagger_rounds} (allowed: 0 or more)")
    if dagger_epochs is not None and dagger_epochs < 1:
        raise ValueError(f"warm_start.dagger_epochs: {dagger_epochs} (allowed: 1 or more)")
    for role, name in (("baseline", baseline), ("after_failure", after_failure)):
        if name and name.endswith("_closed_loop"):
            # One teacher labels every env's steps: a controller with state (a filter and
            # integrators per episode) would mix the envs.
            raise ValueError(
                f"warm_start.{role} = {name!r}: a closed-loop baseline keeps state per "
                "episode and cannot teach several envs at once; use an open-loop one"
            )
    ref_env = HexapodCPGEnv(**env_kwargs)
    expert = make_baseline(baseline, ref_env)
    fallback: Any = None
    if after_failure == DAMAGE_TEACHER:
        fallback = DamageTeacher(ref_env, **DAMAGE_RULE)
    elif after_failure:
        fallback = make_baseline(after_failure, ref_env)
    rng = np.random.default_rng(seed)
    gamma = float(getattr(model, "gamma", 0.99))
    gen = torch.Generator().manual_seed(seed)
    raw_all: list[Any] = []
    y_all: list[Any] = []
    g_all: list[Any] = []

    def student(obs: Any) -> Any:
        return model.predict(venv.normalize_obs(obs), deterministic=True)[0]

    losses: dict[str, float] = {}
    for round_ in range(dagger_rounds + 1):
        actor = None if round_ == 0 else student
        raw, targets, rewards, dones = collect(
            venv, expert, fallback, steps, noise, rng, actor=actor
        )
        ret = _returns(np.array(rewards, dtype=np.float64), np.array(dones), gamma)
        raw_all.append(np.concatenate(raw))
        y_all.append(np.concatenate(targets))
        g_all.append(ret.reshape(-1))
        # Normalised with the statistics as they are now, which the collection updated.
        x = torch.as_tensor(venv.normalize_obs(np.concatenate(raw_all)), dtype=torch.float32)
        y = torch.as_tensor(np.concatenate(y_all), dtype=torch.float32)
        g = torch.as_tensor(np.concatenate(g_all), dtype=torch.float32)
        n_epochs = epochs if round_ == 0 or dagger_epochs is None else dagger_epochs
        losses = _fit(model, x, y, g, n_epochs, learning_rate, batch_size, gen)
    venv.reset()
    return {**losses, "samples": float(sum(len(r) for r in raw_all))}
