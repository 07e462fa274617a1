"""An interrupted ``train.py`` run says where it stopped and how to go on; ``-i`` continues its count."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from sb3_mpac import MPO
from sb3_mpac.common.buffers import IncompatibleBufferError
from sb3_mpac.zoo import interrupted_message

ROOT = Path(__file__).resolve().parent.parent
ENV = "SafePointMass-v0"
SMALL = ["learning_starts:200", "train_freq:100", "gradient_steps:20", "batch_size:32"]
NO_CALLBACKS = ["--eval-freq", "-1", "--save-freq", "-1"]
#: the interrupted run's length: far more than it reaches before the interrupt on any machine (20,000
#: steps once finished before its output reached the test, on a fast machine with buffered output)
LONG = 500_000


def command(logs: Path, n: int, *extra: str) -> list[str]:
    train = [sys.executable, str(ROOT / "scripts" / "train.py"), "--algo", "mpo", "--env", ENV]
    return [*train, "-n", str(n), "-f", str(logs), *NO_CALLBACKS, *extra, "-params", *SMALL]


def saved_counts(zip_path: Path) -> tuple[int, int]:
    data = json.loads(zipfile.ZipFile(zip_path).read("data"))
    return data["num_timesteps"], data["_n_updates"]


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A long run stopped by SIGINT (Ctrl-C) after its first updates, with its buffer saved."""
    logs = tmp_path_factory.mktemp("logs")
    process = subprocess.Popen(
        command(logs, LONG, "--save-replay-buffer"),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},  # each line as it is printed, not in blocks
        # Python turns SIGINT into KeyboardInterrupt only where it starts with SIGINT's default action,
        # and a shell's background job (`... &`) inherits SIGINT ignored: restore the default for it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    seen, start = [], time.monotonic()
    for line in process.stdout:  # the Zoo's verbose log: the first table with updates in it
        seen.append(line)
        if "n_updates" in line or time.monotonic() - start > 240:
            break
    process.send_signal(signal.SIGINT)
    out, _ = process.communicate(timeout=240)
    return logs, "".join(seen) + out, process.returncode


def test_an_interrupted_run_says_where_it_stopped_and_how_to_continue(interrupted):
    logs, out, returncode = interrupted
    assert returncode == 0, out[-3000:]
    zip_path = logs / "mpo" / f"{ENV}_1" / f"{ENV}.zip"
    steps, updates = saved_counts(zip_path)
    assert 0 < steps < LONG and updates > 0
    assert f"Interrupted at step {steps} of {LONG} ({updates} updates)" in out
    assert f"-i {zip_path} -n {LONG - steps}" in out
    assert (zip_path.parent / "replay_buffer.pkl").exists()  # asked for, so saved on interrupt too
    assert "replay buffer was not saved" not in out


def test_continuing_keeps_counting_and_does_not_redo_the_warm_up(interrupted):
    logs, _, _ = interrupted
    first = logs / "mpo" / f"{ENV}_1" / f"{ENV}.zip"
    steps, updates = saved_counts(first)
    result = subprocess.run(command(logs, 300, "-i", str(first)), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert f"Continuing {first} from step {steps}" in result.stdout
    after_steps, after_updates = saved_counts(logs / "mpo" / f"{ENV}_2" / f"{ENV}.zip")
    assert after_steps == steps + 300
    # learning_starts (200) is behind: 3 blocks of 100 steps x 20 updates, none skipped for a warm-up
    assert after_updates == updates + 60


def test_continuing_with_another_n_envs_is_a_clear_error(interrupted):
    logs, _, _ = interrupted
    first = logs / "mpo" / f"{ENV}_1" / f"{ENV}.zip"
    result = subprocess.run(
        [*command(logs, 300, "-i", str(first)), "n_envs:2"], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 2, result.stderr[-3000:]
    assert re.search(
        r"error: The replay buffer in .*replay_buffer.pkl does not fit this model: it has n_envs 1 "
        r"\(this model's: 2\)",
        result.stderr,
    )
    assert "Traceback" not in result.stderr


def test_an_interrupted_run_without_its_buffer_says_so():
    from types import SimpleNamespace

    manager = SimpleNamespace(
        save_path="logs/mpo/X_1", env_name="X", algo="mpo", _target_timesteps=1000, save_replay_buffer=False
    )
    model = SimpleNamespace(num_timesteps=400, _n_updates=30, replay_buffer=object())
    message = interrupted_message(manager, model)
    assert "Interrupted at step 400 of 1000 (30 updates)" in message
    assert "-i logs/mpo/X_1/X.zip -n 600" in message
    assert "The replay buffer was not saved (run with --save-replay-buffer" in message
    manager.save_replay_buffer = True
    assert "not saved" not in interrupted_message(manager, model)


def test_a_buffer_of_another_shape_is_refused_and_the_current_one_kept(tmp_path):
    from stable_baselines3.common.env_util import make_vec_env

    one = MPO(
        "MlpPolicy",
        ENV,
        policy_kwargs=dict(net_arch=[8]),
        buffer_size=50,
        learning_starts=10,
        train_freq=10,
        gradient_steps=1,
        batch_size=8,
    )
    one.learn(20)
    one.save_replay_buffer(tmp_path / "buffer.pkl")
    two = MPO("MlpPolicy", make_vec_env(ENV, n_envs=2), policy_kwargs=dict(net_arch=[8]), buffer_size=50)
    current = two.replay_buffer
    with pytest.raises(IncompatibleBufferError, match=r"n_envs 1 \(this model's: 2\)"):
        two.load_replay_buffer(tmp_path / "buffer.pkl")
    assert two.replay_buffer is current
    same = MPO("MlpPolicy", ENV, policy_kwargs=dict(net_arch=[8]), buffer_size=50)
    same.load_replay_buffer(tmp_path / "buffer.pkl")
    assert same.replay_buffer.pos == one.replay_buffer.pos
