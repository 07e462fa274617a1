"""Exact snapshots: a run killed after a snapshot and resumed ends where the uninterrupted run ends."""

from __future__ import annotations

import io
import json
import os
import pickle
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import sb3_mpac  # noqa: F401  (registers the envs)
from sb3_mpac import MPAC
from sb3_mpac.common.snapshot import (
    LOADED_SOURCE,
    TRAINING_INDEPENDENT_SOURCES,
    SnapshotCallback,
    SnapshotError,
    _SnapshotPickler,
    load_snapshot,
    read_snapshot_header,
    save_snapshot,
    source_hash,
)

ROOT = Path(__file__).resolve().parent.parent
TINY = [
    "learning_starts:300",
    "train_freq:250",
    "gradient_steps:4",
    "batch_size:32",
    "policy_kwargs:dict(net_arch=[8])",
]
#: MPAC as the README recommends it for the cartpole: the PID Lagrangian on recent episodes, the
#: per-component E-step, fixed weights (state the paper's CRPO default does not have)
RECOMMENDED = [
    "safety:'lagrangian'",
    "constraint_states:'recent'",
    "e_step:'per_component'",
    "component_kl_epsilons:[0.01,0.01,0.1]",
    "cost_e_step:'penalty'",
    "lagrangian_pid:[0.3,1e-4,0.0]",
    "weighting:'fixed'",
    "fixed_weights:[0.0,0.0,1.0]",
]


def _steps(env: gym.Env, n: int) -> list[tuple]:
    out = []
    for _ in range(n):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs.tobytes(), reward, info["cost"], info["vector_reward"].tobytes()))
        if terminated or truncated:
            out.append(env.reset()[0].tobytes())
    return out


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("CartpoleSwingup-RWRL", {}),
        (
            "WalkerWalk-RWRL",
            {"perturb_spec": {"param": "torso_length", "scheduler": "uniform", "min": 0.2, "max": 0.4}},
        ),
    ],
)
def test_an_rwrl_env_unpickled_mid_episode_goes_on_as_the_original(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=3)
    env.action_space.seed(3)
    _steps(env, 1300)  # past an episode end (and, with the perturbation, a rebuilt model)
    copy = pickle.loads(_dumps(env))
    assert _steps(copy, 1200) == _steps(env, 1200)  # rewards and costs read the copy's own physics


def _dumps(obj) -> bytes:
    buffer = io.BytesIO()
    _SnapshotPickler(buffer).dump(obj)
    return buffer.getvalue()


def test_a_file_being_written_is_cut_back_to_its_size_at_the_snapshot(tmp_path):
    from stable_baselines3.common.monitor import ResultsWriter

    log = open(tmp_path / "progress.csv", "w")  # noqa: SIM115
    writer = ResultsWriter(str(tmp_path / "run"), header={"t_start": 0}, extra_keys=("cost",))
    log.write("a,b\n1,2\n")
    writer.write_row({"r": 1.0, "l": 10, "t": 0.1, "cost": 0})
    blob = _dumps({"log": log, "writer": writer, "out": sys.stdout})
    log.write("3,4\n")  # written after the snapshot by the run that is then killed
    writer.write_row({"r": 2.0, "l": 10, "t": 0.2, "cost": 1})
    log.flush()
    state = pickle.loads(blob)
    assert state["out"] is sys.stdout
    state["log"].write("5,6\n")
    state["log"].close()
    state["writer"].write_row({"r": 3.0, "l": 10, "t": 0.3, "cost": 0})
    state["writer"].file_handler.close()
    assert (tmp_path / "progress.csv").read_text() == "a,b\n1,2\n5,6\n"
    rows = (tmp_path / "run.monitor.csv").read_text().splitlines()
    assert rows[1:] == ["r,l,t,cost", "1.0,10,0.1,0", "3.0,10,0.3,0"]  # one header, no row of the lost part


def test_a_file_cut_by_someone_else_is_refused(tmp_path):
    path = tmp_path / "x.txt"
    f = open(path, "w")  # noqa: SIM115
    f.write("0123456789")
    blob = _dumps(f)
    f.close()
    path.write_text("01")
    with pytest.raises(SnapshotError, match=r"x.txt: held 10 bytes at the snapshot, now 2"):
        pickle.loads(blob)


def _policy_state(model) -> dict[str, th.Tensor]:
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


def test_resuming_in_python_ends_where_the_uninterrupted_run_ends(tmp_path):
    """MPAC as the paper specifies it (CRPO switch, influence weights, robust targets) on the toy task."""
    kwargs = dict(
        policy_kwargs=dict(net_arch=[8]),
        learning_starts=100,
        train_freq=50,
        gradient_steps=3,
        batch_size=16,
        seed=4,
    )
    straight = MPAC("MlpPolicy", "SafePointMass-v0", **kwargs)
    straight.learn(600)  # no snapshots: taking them changes nothing either
    run = MPAC("MlpPolicy", "SafePointMass-v0", **kwargs)
    path = tmp_path / "snapshot.pkl"
    run.learn(600, callback=SnapshotCallback(path, 300, verbose=0))
    # the file holds the state at step 300; the model went on to 600 after it
    assert read_snapshot_header(path)["num_timesteps"] == 300
    th.manual_seed(123)  # the global random state is the snapshot's again after the load
    np.random.seed(123)  # noqa: NPY002
    state = load_snapshot(path)
    resumed = state["model"]
    assert (state["remaining"], resumed.num_timesteps) == (300, 300)
    resumed.learn(state["remaining"], callback=state["callbacks"], reset_num_timesteps=False)
    assert resumed.num_timesteps == straight.num_timesteps == 600
    assert resumed._n_updates == straight._n_updates
    expected, got = _policy_state(straight), _policy_state(resumed)
    assert all(th.equal(expected[k], got[k]) for k in expected)
    assert resumed._custom_logger is False  # learn() configures its logger again next time


def test_a_snapshot_of_other_sources_is_refused(tmp_path, monkeypatch):
    model = MPAC("MlpPolicy", "SafePointMass-v0", policy_kwargs=dict(net_arch=[8]), train_freq=50)
    model.learn(100, callback=SnapshotCallback(tmp_path / "s.pkl", 50, verbose=0))
    assert read_snapshot_header(tmp_path / "s.pkl")["num_timesteps"] == 50
    monkeypatch.setattr("sb3_mpac.common.snapshot.LOADED_SOURCE", "0" * 64)
    with pytest.raises(SnapshotError, match=r"written by other sources of sb3_mpac .*restart the run"):
        load_snapshot(tmp_path / "s.pkl")


def test_the_source_hash_follows_the_training_code_and_not_the_job_runner_or_the_report(tmp_path):
    import shutil

    package = ROOT / "sb3_mpac"
    assert source_hash(package) == LOADED_SOURCE  # the package as this process loaded it
    copy = tmp_path / "sb3_mpac"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert source_hash(copy) == LOADED_SOURCE
    assert all((copy / name).is_file() for name in TRAINING_INDEPENDENT_SOURCES)
    for name in TRAINING_INDEPENDENT_SOURCES:  # run before or after training: editing them keeps snapshots
        with open(copy / name, "a") as f:
            f.write("\n# edited\n")
    assert source_hash(copy) == LOADED_SOURCE
    with open(copy / "mpac" / "mpac.py", "a") as f:  # the training code: a snapshot of it is refused
        f.write("\n# edited\n")
    edited = source_hash(copy)
    assert edited != LOADED_SOURCE
    (copy / "common" / "new_module.py").write_text("X = 1\n")  # a new module counts too
    assert source_hash(copy) not in (edited, LOADED_SOURCE)


def test_a_run_with_an_unpicklable_part_says_what_a_snapshot_needs(tmp_path):
    import threading

    model = MPAC("MlpPolicy", "SafePointMass-v0", policy_kwargs=dict(net_arch=[8]))
    model.lock = threading.Lock()  # e.g. something a user attached
    with pytest.raises(SnapshotError, match="cannot snapshot this run"):
        save_snapshot(tmp_path / "s.pkl", model)
    assert not (tmp_path / "s.pkl").exists() and not list(tmp_path.iterdir())
    # in a training run it is a warning, once, and the training goes on without snapshots
    model = MPAC("MlpPolicy", "SafePointMass-v0", policy_kwargs=dict(net_arch=[8]), train_freq=50)
    model.lock = threading.Lock()
    with pytest.warns(
        UserWarning, match="cannot snapshot this run .* the run goes on without snapshots"
    ) as seen:
        model.learn(200, callback=SnapshotCallback(tmp_path / "s.pkl", 50, verbose=0))
    assert model.num_timesteps == 200 and len(seen) == 1 and not list(tmp_path.iterdir())


class _RaisesWhenPickled:
    def __init__(self, error: BaseException):
        self.error = error

    def __reduce__(self):
        raise self.error


@pytest.mark.parametrize("error", [ValueError("odd state"), KeyboardInterrupt()])
def test_any_failure_while_writing_leaves_no_partial_file(tmp_path, error):
    # an error a pickler does not usually raise is a SnapshotError too; an interrupt stays an interrupt;
    # neither leaves the half-written temporary file, and the previous snapshot stays
    model = MPAC("MlpPolicy", "SafePointMass-v0", policy_kwargs=dict(net_arch=[8]))
    save_snapshot(tmp_path / "s.pkl", model, in_learn=False)
    before = (tmp_path / "s.pkl").read_bytes()
    model.odd = _RaisesWhenPickled(error)
    expected = SnapshotError if isinstance(error, Exception) else type(error)
    with pytest.raises(expected):
        save_snapshot(tmp_path / "s.pkl", model, in_learn=False)
    assert [p.name for p in tmp_path.iterdir()] == ["s.pkl"] and (tmp_path / "s.pkl").read_bytes() == before


def test_the_snapshot_frequency_must_be_positive():
    with pytest.raises(ValueError, match=r"every must be a positive number of env steps, got 0"):
        SnapshotCallback("s.pkl", 0)


# --------------------------------------------------------------------------- train.py
def _train(logs: Path, n: int, *extra: str) -> list[str]:
    command = [
        sys.executable,
        str(ROOT / "scripts" / "train.py"),
        "--algo",
        "mpac",
        "--env",
        "CartpoleSwingup-RWRL",
    ]
    command += ["-n", str(n), "--seed", "2", "-f", str(logs), "--eval-freq", "1000", "--eval-episodes", "1"]
    return [*command, "--save-freq", "-1", *extra, "-params", *TINY, *RECOMMENDED]


ENV = {**os.environ, "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}


def _zip_state(path: Path) -> tuple[dict, dict[str, th.Tensor]]:
    with zipfile.ZipFile(path) as z:
        data = json.loads(z.read("data"))
        policy = th.load(io.BytesIO(z.read("policy.pth")))
    return data, policy


@pytest.fixture(scope="module")
def killed_and_resumed(tmp_path_factory):
    """Recommended MPAC on the cartpole, run straight, and killed after its first snapshot and resumed."""
    root = tmp_path_factory.mktemp("snapshots")
    straight = subprocess.run(
        _train(root / "a", 3000, "--snapshot-freq", "1000"), env=ENV, capture_output=True, text=True
    )
    assert straight.returncode == 0, straight.stderr[-3000:]
    process = subprocess.Popen(
        _train(root / "b", 3000, "--snapshot-freq", "1000"),
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    seen = []
    for line in process.stdout:
        seen.append(line)
        if line.startswith("[snapshot] step"):
            process.send_signal(signal.SIGKILL)
            break
    process.wait()
    run = root / "b" / "mpac" / "CartpoleSwingup-RWRL_1"
    assert process.returncode == -signal.SIGKILL, "".join(seen)[-3000:]
    assert not (run / "CartpoleSwingup-RWRL.zip").exists()
    resumed = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), "--resume", str(run / "snapshot.pkl")],
        env=ENV,
        capture_output=True,
        text=True,
    )
    return root, straight, resumed


def test_a_killed_train_py_run_resumes_to_the_uninterrupted_result(killed_and_resumed):
    root, straight, resumed = killed_and_resumed
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "[snapshot] resuming at step 1000 from" in resumed.stdout
    a, b = (root / x / "mpac" / "CartpoleSwingup-RWRL_1" for x in "ab")
    (data_a, policy_a), (data_b, policy_b) = (
        _zip_state(a / "CartpoleSwingup-RWRL.zip"),
        _zip_state(b / "CartpoleSwingup-RWRL.zip"),
    )
    assert (
        (data_b["num_timesteps"], data_b["_n_updates"])
        == (data_a["num_timesteps"], data_a["_n_updates"])
        == (3000, 44)
    )
    assert all(th.equal(policy_a[k], policy_b[k]) for k in policy_a)
    evals_a, evals_b = np.load(a / "evaluations.npz"), np.load(b / "evaluations.npz")
    for key in ("timesteps", "results", "costs"):
        np.testing.assert_array_equal(evals_a[key], evals_b[key])

    def episodes(path: Path) -> list[list[str]]:  # without the wall-clock column t
        rows = path.read_text().splitlines()[2:]
        return [r.split(",")[:2] + r.split(",")[3:] for r in rows]

    assert (
        episodes(b / "0.monitor.csv") == episodes(a / "0.monitor.csv")
        and len(episodes(a / "0.monitor.csv")) == 3
    )
    # a finished run leaves no snapshot behind
    assert not (a / "snapshot.pkl").exists() and not (b / "snapshot.pkl").exists()


def test_resume_takes_no_other_flags_and_a_bad_frequency_is_named(tmp_path):
    train = [sys.executable, str(ROOT / "scripts" / "train.py")]
    both = subprocess.run([*train, "--resume", "x.pkl", "--seed", "3"], capture_output=True, text=True)
    assert both.returncode == 2 and "--resume takes no other flags" in both.stderr
    missing = subprocess.run([*train, "--resume", str(tmp_path / "none.pkl")], capture_output=True, text=True)
    assert missing.returncode == 2 and "none.pkl" in missing.stderr and "Traceback" not in missing.stderr
    bad = subprocess.run(
        [*train, "--algo", "mpo", "--env", "SafePointMass-v0", "--snapshot-freq", "-5"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "--snapshot-freq '-5': expected a number of env steps >= 0" in bad.stderr
