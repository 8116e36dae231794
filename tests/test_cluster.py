"""train/ on a Ray cluster: two nodes on this machine (a head and a second node, each with
one CPU, started here with ``ray.cluster_utils.Cluster``), env actors against the local
vector env, sweeps spread over the nodes, a lost node, an interrupted sweep resumed.

Every address is the loopback (Ray's single-machine switch, ``train.cluster.LOOPBACK_ONLY``);
the cluster is stopped at the end of the module; every wait is bounded.
"""

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

# Ray's single-machine switch, read when Ray is imported: the nodes, the drivers and their
# workers bind and connect on the loopback only (train.cluster.LOOPBACK_ONLY).
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
pytest.importorskip("ray")
pytest.importorskip("stable_baselines3")

from train import cluster as cl  # noqa: E402
from train.config import TINY_SETS  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: One tiny train.train run per trial (as tests/test_train.py's TINY).
TINY_SET = ["--timesteps=512", *TINY_SETS]
REPORT_ARGS = (
    "--episodes=2 --workers=1 --no-grid --no-recovery --no-video --scenarios flat "
    "--oracle-episodes=2 --controllers policy tripod"
)
#: A bound on a sweep, so that a hang fails (not a timing): beside two CPU hogs
#: (``scripts/stress_tests.py --whole``) one tiny trial took about 8 minutes, and the lost-node test
#: runs up to three of them one after another.
SWEEP_TIMEOUT_S = 2400


class TwoNodes:
    def __init__(self) -> None:
        from ray.cluster_utils import Cluster

        self.cluster = Cluster(
            initialize_head=True,
            head_node_args={"num_cpus": 1, "include_dashboard": False},
        )
        self.head = self.cluster.head_node.node_id
        self.second = self.add_second()

    def add_second(self):  # noqa: ANN201
        node = self.cluster.add_node(num_cpus=1, resources={"second": 1})
        self.cluster.wait_for_nodes()
        self.second = node
        return node

    @property
    def address(self) -> str:
        return self.cluster.address


@pytest.fixture(scope="module")
def nodes(tmp_path_factory):
    import ray

    from train.sweep import HOLD_ENV

    assert os.environ[cl.LOOPBACK_ONLY] == "0"
    # The nodes' processes inherit this: a trial holds at its start while the folder holds
    # ``hold`` (train.sweep.HOLD_ENV), which only the lost-node test creates.
    before = os.environ.get(HOLD_ENV)
    os.environ[HOLD_ENV] = str(tmp_path_factory.mktemp("hold"))
    two = TwoNodes()
    try:
        cl.connect(two.address)
        yield two
    finally:
        ray.shutdown()
        two.cluster.shutdown()
        if before is None:
            os.environ.pop(HOLD_ENV, None)
        else:
            os.environ[HOLD_ENV] = before


# ---------------------------------------------------------------------------- versions
def test_every_node_reports_this_machines_versions(nodes):
    found = cl.check_nodes(cl.TRAIN_PACKAGES)
    assert {n["node_id"] for n in found} == {nodes.head, nodes.second.node_id}
    assert all(n["ip"] == "127.0.0.1" for n in found)
    mine = cl.versions()
    assert mine["hexapod_env build"] is not None and mine["stable-baselines3"] is not None
    assert all(n["versions"] == mine for n in found)


def test_a_node_missing_a_package_is_named():
    mine = {"python": "3.11.7", "stable-baselines3": "2.9.2", "mujoco": "4.0.1"}
    node = {"node_id": "ab12cd34ef", "ip": "10.0.0.7", "versions": dict(mine)}
    node["versions"].update({"stable-baselines3": None, "mujoco": "4.0.0"})
    assert cl.differences(mine, [node]) == [
        "node 10.0.0.7 (ab12cd34): stable-baselines3 is missing (this machine has 2.9.2)",
        "node 10.0.0.7 (ab12cd34): mujoco 4.0.0 (this machine has 4.0.1)",
    ]
    assert cl.differences(mine, [{**node, "versions": mine}]) == []


# ---------------------------------------------------------------------------- env actors
def _steps(venv, n_steps: int, seed: int):
    rng = np.random.default_rng(seed)
    venv.seed(seed)
    out = [venv.reset()]
    for _ in range(n_steps):
        actions = rng.uniform(-1, 1, (venv.num_envs, *venv.action_space.shape)).astype(np.float32)
        venv.step_async(actions)
        obs, rewards, dones, infos = venv.step_wait()
        out.append((obs, rewards, dones, infos))
    return out


def test_env_actors_on_both_nodes_equal_the_local_vector_env_bit_for_bit(nodes):
    from train.ray_vec_env import RESTARTED, RayVecEnv
    from train.vec_env import INFO_KEYS, NativeVecEnv

    kwargs = {"max_episode_s": 0.3, "terrain": "rough", "friction_range": [0.5, 1.0]}
    remote = RayVecEnv("HexapodCPG-v0", 2, 2, kwargs, start_timeout_s=120)
    local = NativeVecEnv("HexapodCPG-v0", 4, kwargs)
    try:
        assert sorted(remote.node_ids) == sorted([nodes.head, nodes.second.node_id])
        got, want = _steps(remote, 8, seed=7), _steps(local, 8, seed=7)
        np.testing.assert_array_equal(got[0], want[0])
        episodes = 0
        for (o, r, d, i), (o2, r2, d2, i2) in zip(got[1:], want[1:], strict=True):
            np.testing.assert_array_equal(o, o2)
            np.testing.assert_array_equal(r, r2)
            np.testing.assert_array_equal(d, d2)
            for a, b in zip(i, i2, strict=True):
                assert a.pop(RESTARTED) is False
                assert set(a) == set(b)
                for key in INFO_KEYS:
                    np.testing.assert_array_equal(a[key], b[key])
                if "terminal_observation" in b:
                    episodes += 1
                    np.testing.assert_array_equal(
                        a["terminal_observation"], b["terminal_observation"]
                    )
                    assert a["episode"]["r"] == b["episode"]["r"]
                    assert a["episode"]["l"] == b["episode"]["l"]
        assert episodes >= 8  # every env finished two 0.3 s episodes: autoresets compared
        assert remote.legs_out() == local.venv.unwrapped.legs_out()
        assert remote.get_attr("command_index") == local.get_attr("command_index")
    finally:
        remote.close()
        local.close()


def _until_dead(actor: object) -> None:
    """Waits until a killed actor's calls fail (``ray.kill`` only sends the kill)."""
    import ray

    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            ray.get(actor.node_id.remote(), timeout=60)  # type: ignore[attr-defined]
        except ray.exceptions.RayActorError:
            return
        time.sleep(0.05)
    pytest.fail("a killed env actor still answers after 120 s")


def test_a_dead_env_actor_is_recreated_and_its_envs_flagged(nodes):
    import ray

    from train.ray_vec_env import RESTARTED, RayVecEnv

    venv = RayVecEnv("HexapodCPG-v0", 2, 2, {"max_episode_s": 5.0}, start_timeout_s=120)
    try:
        venv.seed(0)
        first = venv.reset()
        actions = np.zeros((4, *venv.action_space.shape), dtype=np.float32)
        venv.step_async(actions)
        before, _, _, _ = venv.step_wait()
        ray.kill(venv._actors[1])  # its process dies, as with a lost node
        _until_dead(venv._actors[1])  # the kill is asynchronous: the next step must meet it
        venv.step_async(actions)
        obs, rewards, dones, infos = venv.step_wait()
        assert [i[RESTARTED] for i in infos] == [False, False, True, True]
        assert dones.tolist() == [False, False, True, True]
        assert rewards[2:].tolist() == [0.0, 0.0]
        for i in (2, 3):  # the cut episodes end as truncated, from their last observation
            assert infos[i]["TimeLimit.truncated"] is True
            np.testing.assert_array_equal(infos[i]["terminal_observation"], before[i])
            assert "episode" not in infos[i]
        assert np.isfinite(obs).all() and not np.array_equal(obs[2:], first[2:])
        assert venv.restarts == [0, 1]
        venv.step_async(actions)
        _, _, dones, infos = venv.step_wait()  # the new actor steps on
        assert not dones.any() and not any(i[RESTARTED] for i in infos)
    finally:
        venv.close()


def test_an_env_actor_that_cannot_be_recreated_stops_with_a_clear_error(nodes):
    import ray

    from train.ray_vec_env import EnvWorkerError, RayVecEnv

    # The only "second" resource is the second node's: once another actor holds it, a lost
    # env actor has nowhere to go. The first start may take its time (a loaded machine
    # imports MuJoCo slowly); the recreation, which can never find room, waits 8 s.
    venv = RayVecEnv("HexapodCPG-v0", 1, 1, {}, resources={"second": 1}, step_timeout_s=60)
    holder = None
    try:
        assert venv.node_ids == [nodes.second.node_id]
        venv.seed(0)
        venv.reset()
        ray.kill(venv._actors[0])

        @ray.remote(num_cpus=0, resources={"second": 1})
        class Holder:
            def ready(self) -> bool:
                return True

        holder = Holder.remote()
        assert ray.get(holder.ready.remote(), timeout=60)
        venv.start_timeout_s = 8.0
        venv.step_async(np.zeros((1, *venv.action_space.shape), dtype=np.float32))
        # Bounded by start_timeout_s, not a hang: the error says it waited that long.
        with pytest.raises(
            EnvWorkerError,
            match=r"env worker 0 \(envs 0 ..= 0\) could not be recreated after it died .*"
            r"no node had room for it \(1 CPU, \{'second': 1\}\) within 8 s",
        ):
            venv.step_wait()
    finally:
        if holder is not None:
            ray.kill(holder)
        for a in venv._actors:
            ray.kill(a)


def test_ray_vec_env_refuses_bad_counts(nodes):
    from train.ray_vec_env import RayVecEnv

    with pytest.raises(ValueError, match=r"num_workers = 0 is out of range: allowed 1 ..= 1024"):
        RayVecEnv("HexapodCPG-v0", 0, 2)
    with pytest.raises(ValueError, match=r"envs_per_worker = 5000 is out of range"):
        RayVecEnv("HexapodCPG-v0", 1, 5000)


def test_sb3_run_with_two_env_actors_equals_the_local_vector_envs_run(nodes, tmp_path, capsys):
    """One PPO rollout (after the warm start, which steps the same envs) from two env
    actors, one per node, against one from the local vector env of the same four envs: the
    normalisation statistics (every observation and reward collected) and the updated
    policy are equal."""
    import pickle

    import torch

    from train.train import train

    over = {
        "total_timesteps": 256,
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 1,
        "warm_start.steps": 32,
        "warm_start.epochs": 1,
        "eval_freq": 10_000,
        "eval_episodes": 1,
        "checkpoint_freq": 10_000,
        "env_kwargs.max_episode_s": 2.0,
    }
    remote = train(
        "ppo",
        "quick",
        5,
        tmp_path / "remote",
        overrides=over,
        progress=False,
        env_workers=2,
        envs_per_worker=2,
    )
    printed = capsys.readouterr().out
    line = next(x for x in printed.splitlines() if x.startswith("env workers: 2 x 2 envs"))
    assert nodes.head[:8] in line and nodes.second.node_id[:8] in line
    local = train(
        "ppo", "quick", 5, tmp_path / "local", overrides={**over, "n_envs": 4}, progress=False
    )

    def stats(run):
        with (run / "vecnormalize.pkl").open("rb") as f:
            vn = pickle.load(f)
        return vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count, vn.ret_rms.mean, vn.ret_rms.var

    for a, b in zip(stats(remote), stats(local), strict=True):
        np.testing.assert_array_equal(a, b)
    from stable_baselines3 import PPO

    pa = PPO.load(remote / "model.zip", device="cpu").policy.state_dict()
    pb = PPO.load(local / "model.zip", device="cpu").policy.state_dict()
    assert pa.keys() == pb.keys()
    for k in pa:
        assert torch.equal(pa[k], pb[k]), k
    import yaml

    cfg = yaml.safe_load((remote / "config.yml").read_text())
    assert cfg["env_workers"] == {"workers": 2, "envs_per_worker": 2}
    assert cfg["hyperparams"]["n_envs"] == 4


def test_train_refuses_half_of_the_env_worker_options(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "train.train", f"--out={tmp_path / 'r'}", "--env-workers=2"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "--env-workers and --envs-per-worker go together" in r.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "train.train",
            f"--out={tmp_path / 'r'}",
            "--env-workers=0",
            "--envs-per-worker=2",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "--env-workers = 0 is out of range: allowed 1 ..= 1024" in r.stderr


# ---------------------------------------------------------------------------- sweeps
class Sweep:
    """``python -m train.sweep`` in a subprocess whose output lines are collected."""

    def __init__(self, address: str, out: Path, *args: str) -> None:
        cmd = [
            sys.executable,
            "-m",
            "train.sweep",
            f"--address={address}",
            "--algo=ppo",
            "--preset=quick",
            f"--out={out}",
            *TINY_SET,
            *args,
        ]
        self.proc = subprocess.Popen(
            cmd,
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.deadline = time.monotonic() + SWEEP_TIMEOUT_S

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, text: str) -> str:
        while time.monotonic() < self.deadline:
            for line in list(self.lines):
                if text in line:
                    return line
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.5)
        self.kill()
        raise AssertionError(f"no line with {text!r}:\n" + "\n".join(self.lines[-60:]))

    def finish(self) -> int:
        try:
            rc = self.proc.wait(timeout=max(1.0, self.deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(
                "the sweep did not finish:\n" + "\n".join(self.lines[-60:])
            ) from None
        self._reader.join(timeout=30)
        self._close()
        return rc

    def _close(self) -> None:
        if self.proc.stdout is not None and not self._reader.is_alive():
            self.proc.stdout.close()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=60)
        self._reader.join(timeout=30)
        self._close()

    def output(self) -> str:
        return "\n".join(self.lines[-80:])


def test_a_sweep_spreads_over_both_nodes_resumes_and_builds_the_report(nodes, tmp_path):
    """Four trials (seeds 0-3) over the two one-CPU nodes; interrupted (Ctrl-C) once the
    first trial has finished and resumed: the finished trial is not run again, every run
    folder is gathered under DIR/runs on the head and the multi-seed report is built."""
    out = tmp_path / "sweep"
    first = Sweep(nodes.address, out, "--seeds=0-3", f"--report-args={REPORT_ARGS}")
    line = first.wait_for(" finished on node ")
    done_first = re.search(r"trial (\S+) finished on node", line).group(1)
    first.proc.send_signal(signal.SIGINT)
    rc = first.finish()
    assert rc != 0, first.output()  # interrupted: not every trial finished, no report
    assert not (out / "report").exists()
    ledger = json.loads((out / "sweep.json").read_text())
    assert ledger["trials"][done_first]["status"] == "finished"
    model = out / "runs" / done_first / "model.zip"
    stamp = model.stat().st_mtime_ns

    again = Sweep(nodes.address, out, "--seeds=0-3", "--resume", f"--report-args={REPORT_ARGS}")
    rc = again.finish()
    assert rc == 0, again.output()
    ledger = json.loads((out / "sweep.json").read_text())
    names = [f"ppo_quick_s{s}" for s in range(4)]
    assert sorted(ledger["trials"]) == names
    assert all(ledger["trials"][n]["status"] == "finished" for n in names), ledger
    assert ledger["trials"][done_first]["starts"] == 1  # not run again
    assert model.stat().st_mtime_ns == stamp
    used = {ledger["trials"][n]["node_id"] for n in names}
    assert used == {nodes.head, nodes.second.node_id}, ledger
    for n in names:
        run = out / "runs" / n
        assert (run / "model.zip").is_file() and (run / "config.yml").is_file(), n
        assert ledger["trials"][n]["run_folder"] == str(run)
        assert ledger["trials"][n]["timesteps"] == 512
    metrics = json.loads((out / "report" / "metrics.json").read_text())
    assert {f"policy@{n}" for n in names} <= set(metrics["summary"])
    assert metrics["policy"]["flat"]["runs"] == 4


def _held(folder: Path, node: str, sweep: Sweep) -> str:
    """Waits until a trial holds on ``node`` (``train.sweep.HOLD_ENV``); returns its name."""
    while time.monotonic() < sweep.deadline:
        found = sorted(folder.glob(f"*.{node}.held"))
        if found:
            return found[0].name.split(".")[0]
        if sweep.proc.poll() is not None:
            break
        time.sleep(0.05)
    sweep.kill()
    pytest.fail(f"no trial held on node {node}:\n{sweep.output()}")


def test_losing_the_second_node_mid_sweep_retries_its_trial_on_the_head(nodes, tmp_path):
    """The second node is removed while its trial runs there (held at its start, so on any
    machine before it could finish): the trial fails there and is retried on a node that
    survived."""
    from train.sweep import HOLD_ENV

    out = tmp_path / "lost"
    hold = Path(os.environ[HOLD_ENV])
    (hold / "hold").write_text("")
    removed = nodes.second.node_id
    sweep = Sweep(nodes.address, out, "--seeds=0-1", "--no-report", "--max-failures=2")
    try:
        lost = _held(hold, removed, sweep)
        nodes.cluster.remove_node(nodes.second)
        (hold / "hold").unlink()
        rc = sweep.finish()
    finally:
        (hold / "hold").unlink(missing_ok=True)
        sweep.kill()
        nodes.add_second()
    assert rc == 0, sweep.output()
    ledger = json.loads((out / "sweep.json").read_text())
    entry = ledger["trials"][lost]
    # Retried on a node that survived: the head, or on a loaded machine a node the fixture
    # re-added for an earlier test whose removal Ray had not finished (a fresh clone's run
    # once placed it there); never on the node that was removed.
    assert entry["status"] == "finished" and entry["node_id"] != removed, ledger
    assert entry["failures"] >= 1 and entry["starts"] >= 2, ledger
    assert f"trial {lost} failed (failure 1): retrying it" in sweep.output()
    assert (out / "runs" / lost / "model.zip").is_file()


def test_sweep_refuses_bad_arguments(tmp_path):
    from train.sweep import SweepError, parse_seeds, parse_space

    assert parse_seeds("0-2,7") == [0, 1, 2, 7]
    with pytest.raises(SweepError, match=r"--seeds: 10000 is out of range: training seeds are"):
        parse_seeds("9999-10000")
    with pytest.raises(SweepError, match="runs backwards"):
        parse_seeds("4-2")
    assert parse_space(["learning_rate=loguniform:1e-5:1e-3", "n_epochs=choice:5,10"]) == {
        "learning_rate": ("loguniform", [1e-5, 1e-3]),
        "n_epochs": ("choice", [5, 10]),
    }
    with pytest.raises(SweepError, match=r"--space gamma: distribution 'normal'"):
        parse_space(["gamma=normal:0:1"])
    with pytest.raises(SweepError, match="loguniform needs 0 < LO"):
        parse_space(["learning_rate=loguniform:0:1"])
