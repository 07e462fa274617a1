"""Every hyperparameter is checked before training: Python, Zoo YAML files and ``-params`` alike."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from sb3_mpac import CRPO, MPAC, MPO
from sb3_mpac.common.arguments import (
    HyperparameterError,
    check_names,
    closest_name,
    require_choice,
    require_int,
    require_number,
)
from sb3_mpac.zoo import check_zoo_keys, hyperparams_file

ROOT = Path(__file__).resolve().parent.parent
ENV = "SafePointMass-v0"


def test_closest_name_finds_a_typo_and_nothing_for_noise():
    names = ["learning_starts", "learning_rate", "batch_size"]
    assert closest_name("learnig_starts", names) == "learning_starts"
    assert closest_name("batchsize", names) == "batch_size"
    assert closest_name("xyzzy", names) is None


def test_check_names_names_the_key_its_value_and_the_closest_name():
    with pytest.raises(
        HyperparameterError,
        match=r"MPO has no hyperparameter 'learnig_starts' \(given 500\); did you mean 'learning_starts'",
    ):
        check_names("MPO", {"batch_size": 1, "learnig_starts": 500}, ("batch_size", "learning_starts"))
    with pytest.raises(HyperparameterError, match="valid names: a, b"):
        check_names("X", {"xyzzy": 1}, ("a", "b"))


def test_value_checks_accept_valid_values_and_name_the_bad_ones():
    require_int("n", np.int64(3))
    require_int("gradient_steps", -1, minimum=0, also=(-1,))
    require_number("tau", 1.0, 0.0, 1.0)
    with pytest.raises(HyperparameterError, match="n must be an integer >= 1, got True"):
        require_int("n", True)
    with pytest.raises(HyperparameterError, match="n must be an integer >= 1, got 2.0"):
        require_int("n", 2.0)
    with pytest.raises(HyperparameterError, match=r"tau must be a finite number > 0 and <= 1, got 1.5"):
        require_number("tau", 1.5, 0.0, 1.0)
    with pytest.raises(HyperparameterError, match="got nan"):
        require_number("lr", float("nan"))
    with pytest.raises(HyperparameterError, match="did you mean 'lagrangian'"):
        require_choice("safety", "lagrangain", ("crpo", "lagrangian", None))


def test_the_error_is_both_a_value_error_and_a_type_error():
    # code written for Python's own TypeError on an unknown keyword, or for a ValueError, still catches it
    assert issubclass(HyperparameterError, ValueError) and issubclass(HyperparameterError, TypeError)


@pytest.mark.parametrize(
    "cls, kwargs, message",
    [
        (
            MPAC,
            dict(learnig_starts=500),
            "MPAC has no hyperparameter 'learnig_starts' .*did you mean 'learning_starts'",
        ),
        (CRPO, dict(safty="crpo"), "CRPO has no hyperparameter 'safty' .*did you mean 'safety'"),
        (MPO, dict(batch_size="sixty-four"), "batch_size must be an integer >= 1, got 'sixty-four'"),
        (MPO, dict(learning_starts="1000"), "learning_starts must be an integer >= 0, got '1000' .*YAML"),
        (MPO, dict(learning_rate="1e-3"), "learning_rate must be a finite number >= 0, got '1e-3' .*1.0e-3"),
        (MPO, dict(buffer_size=1e6), "buffer_size must be an integer >= 1, got 1000000.0"),
        (MPO, dict(gamma=1.0), "gamma must be a finite number > 0 and < 1"),
        (MPO, dict(train_freq=(1, "epsiode")), "did you mean 'episode'"),
        (MPO, dict(train_freq="100"), "train_freq"),
        (MPO, dict(gradient_steps=-2), "gradient_steps must be an integer >= 0 or -1"),
        (MPO, dict(robust="False"), "robust must be True or False, got 'False'"),
        (MPO, dict(policy_kwargs="dict(net_arch=[8])"), "policy_kwargs must be a dict or None"),
        (MPAC, dict(e_step="per_componet"), "did you mean 'per_component'"),
    ],
)
def test_python_hyperparameters_are_refused_at_construction(cls, kwargs, message):
    with pytest.raises(HyperparameterError, match=message):
        cls("MlpPolicy", ENV, **kwargs)


def test_valid_hyperparameters_and_schedules_still_construct():
    model = MPO(
        "MlpPolicy",
        ENV,
        learning_rate=lambda progress: 1e-3 * progress,
        train_freq=(1, "episode"),
        gradient_steps=-1,
        batch_size=np.int64(32),
        policy_kwargs=dict(net_arch=[8]),
        learning_starts=0,
    )
    assert model.batch_size == 32


def test_load_checks_names_and_values_of_its_keyword_hyperparameters(tmp_path):
    model = MPO("MlpPolicy", ENV, policy_kwargs=dict(net_arch=[8]), buffer_size=100)
    model.save(tmp_path / "m")
    with pytest.raises(HyperparameterError, match="did you mean 'learning_starts'"):
        MPO.load(tmp_path / "m", env=model.get_env(), learnig_starts=10)
    with pytest.raises(HyperparameterError, match="learning_starts must be an integer >= 0, got '10'"):
        MPO.load(tmp_path / "m", env=model.get_env(), learning_starts="10")
    loaded = MPO.load(tmp_path / "m", env=model.get_env(), learning_starts=10, device="cpu")
    assert loaded.learning_starts == 10


def train_py(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    command = [sys.executable, str(ROOT / "scripts" / "train.py"), "--algo", "mpo", "--env", ENV, "-n", "300"]
    return subprocess.run(
        [*command, "-f", str(cwd / "logs"), *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


@pytest.mark.parametrize(
    "params, message",
    [
        (
            ["learnig_starts:500"],
            "MPO has no hyperparameter 'learnig_starts' (given 500); did you mean 'learning_starts'?",
        ),
        (["learning_starts:'1000'"], "learning_starts must be an integer >= 0, got '1000'"),
    ],
)
def test_train_py_refuses_a_bad_params_item_before_training(tmp_path, params, message):
    result = train_py("-params", *params, cwd=tmp_path)
    assert result.returncode == 2, result.stderr[-2000:]
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert not list((tmp_path / "logs" / "mpo").glob("*/*.zip"))  # nothing trained, nothing saved


def test_train_py_refuses_a_bad_yaml_entry_before_training(tmp_path):
    entries = yaml.safe_load(hyperparams_file("mpo").read_text())
    entries[ENV]["batch_size"] = "sixty-four"
    conf = tmp_path / "mine.yml"
    conf.write_text(yaml.safe_dump({ENV: entries[ENV]}))
    result = train_py("-conf", str(conf), cwd=tmp_path)
    assert result.returncode == 2, result.stderr[-2000:]
    assert "batch_size must be an integer >= 1, got 'sixty-four'" in result.stderr
    assert str(conf) in result.stderr


def test_the_keys_the_zoo_reads_itself_are_checked_too():
    check_zoo_keys({"n_timesteps": 1e5, "n_envs": 2, "batch_size": "checked by the class"})
    with pytest.raises(HyperparameterError, match="n_timesteps must be a finite number >= 0, got '1e5'"):
        check_zoo_keys({"n_timesteps": "1e5"})
    with pytest.raises(HyperparameterError, match="n_envs must be an integer >= 1, got 0"):
        check_zoo_keys({"n_envs": 0})
