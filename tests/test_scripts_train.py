"""scripts/train.py (the RL Zoo's training with sb3_mpac's algorithms) and scripts/enjoy.py, end to end."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from script_loader import load_script

import sb3_mpac
from sb3_mpac.envs import RWRL_IDS, dr_perturb_spec
from sb3_mpac.zoo import ZOO_ALGO_NAMES, algo_class, hyperparams_file

ENV = "CartpoleSwingup-RWRL"
TINY = [
    "learning_starts:50",
    "train_freq:100",
    "gradient_steps:2",
    "batch_size:32",
    "buffer_size:1000",
    "n_action_samples:4",
    'policy_kwargs:"dict(net_arch=[16, 16])"',
]
# what makes each method itself (zoo_hyperparams/<algo>.yml and the presets)
EXPECTED = {
    "mpac": dict(robust=True, safety="crpo", weighting="influence", use_vector_reward=True),
    "mpo": dict(robust=False, safety=None, use_vector_reward=False),
    "crpo": dict(robust=False, safety="crpo", use_vector_reward=False),
    "vdsafe": dict(robust=False, safety="crpo", weighting="fixed", use_vector_reward=True),
    "ramu": dict(robust=True, safety="crpo", use_vector_reward=False),
    "dr": dict(robust=False, safety=None, use_vector_reward=False),
}


def train_tiny(
    log_folder: Path, algo: str, seed: int = 0, n_timesteps: int = 300, extra: list[str] | None = None
):
    argv = ["--algo", algo, "--env", ENV, "-n", str(n_timesteps), "--seed", str(seed), "-f", str(log_folder)]
    argv += ["--verbose", "0", "-params", *TINY, *(extra or [])]
    assert load_script("train").main(argv) == 0


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    for algo in ZOO_ALGO_NAMES:
        train_tiny(logs, algo)
    return logs


@pytest.mark.parametrize("algo", ZOO_ALGO_NAMES)
def test_train_each_algo_saves_a_zip_of_the_right_class(trained, algo):
    run = trained / algo / f"{ENV}_1"
    for path in (run / f"{ENV}.zip", run / "0.monitor.csv", run / ENV / "config.yml", run / ENV / "args.yml"):
        assert path.is_file(), path
    cls = algo_class(algo)
    assert cls is getattr(sb3_mpac, {"dr": "MPO", "vdsafe": "VDSafe"}.get(algo, algo.upper()))
    model = cls.load(run / f"{ENV}.zip", device="cpu")
    assert type(model) is cls
    for name, value in EXPECTED[algo].items():
        assert getattr(model, name) == value, (algo, name)
    assert model.num_timesteps == 300
    assert model.batch_size == 32 and model.n_action_samples == 4  # -params reached the model
    config = yaml.load((run / ENV / "config.yml").read_text(), Loader=yaml.UnsafeLoader)
    assert config["policy_kwargs"] == "dict(net_arch=[16, 16])" and config["learning_rate"] == 3.0e-4
    args = yaml.load((run / ENV / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
    assert args["conf_file"] == str(hyperparams_file(algo)) and args["gym_packages"] == ["sb3_mpac"]
    assert args["eval_freq"] == 10000 and args["eval_episodes"] == 3 and args["save_freq"] == 50000  # Table 2
    if algo == "dr":
        assert config["env_kwargs"] == {"perturb_spec": dr_perturb_spec(ENV)}


def test_yaml_files_hold_table2_for_every_env_and_the_same_architecture():
    for algo in ZOO_ALGO_NAMES:
        entries = yaml.safe_load(hyperparams_file(algo).read_text())
        assert sorted(entries) == sorted(RWRL_IDS), algo
        for env_id, hp in entries.items():
            assert hp["n_timesteps"] == 500_000 and hp["batch_size"] == 256 and hp["gamma"] == 0.99
            assert hp["learning_rate"] == 3.0e-4 and hp["learning_starts"] == 10_000 and hp["tau"] == 0.005
            assert hp["train_freq"] == 3000 and hp["gradient_steps"] == -1 and hp["buffer_size"] == 1_000_000
            assert eval(hp["policy_kwargs"]) == {"net_arch": [256, 256, 256]}
            assert hp["n_action_samples"] == 20 and hp["kl_epsilon"] == 0.1
            if algo == "dr":
                assert hp["env_kwargs"] == {"perturb_spec": dr_perturb_spec(env_id)}
            else:
                assert "env_kwargs" not in hp


def test_zoo_flags_keep_working(tmp_path):
    # a second run goes to _2, -params overrides the YAML, --save-freq makes checkpoints
    train_tiny(tmp_path, "mpo", seed=3, n_timesteps=200, extra=["n_critics:1"])
    train_tiny(tmp_path, "mpo", seed=4, n_timesteps=200)
    assert (tmp_path / "mpo" / f"{ENV}_2" / f"{ENV}.zip").is_file()
    model = algo_class("mpo").load(tmp_path / "mpo" / f"{ENV}_1" / f"{ENV}.zip")
    assert model.n_critics == 1 and model.num_timesteps == 200
    argv = ["--algo", "crpo", "--env", ENV, "-n", "150", "--seed", "5", "-f", str(tmp_path), "--verbose", "0"]
    argv += ["--save-freq", "100", "--eval-freq", "-1", "-params", *TINY]
    assert load_script("train").main(argv) == 0
    assert (tmp_path / "crpo" / f"{ENV}_1" / "rl_model_100_steps.zip").is_file()
    args = yaml.load(
        (tmp_path / "crpo" / f"{ENV}_1" / ENV / "args.yml").read_text(), Loader=yaml.UnsafeLoader
    )
    assert args["seed"] == 5 and args["save_freq"] == 100 and args["eval_freq"] == -1


def test_unknown_algo_and_env_list_the_valid_ones(tmp_path, capsys):
    train = load_script("train")
    with pytest.raises(SystemExit) as exit_info:
        train.main(["--algo", "mpacc", "--env", ENV, "-f", str(tmp_path)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'mpacc'" in err and "'mpac'" in err and "'ramu'" in err
    assert train.main(["--algo", "mpac", "--env", "CartpoleSwingup-RWLR", "-f", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "Unknown env 'CartpoleSwingup-RWLR'" in err and "WalkerWalk-RWRL" in err
    # a registered env without an entry in the algo's YAML: said before the Zoo's traceback
    assert train.main(["--algo", "dr", "--env", "SafePointMass-v0", "-f", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "dr.yml has hyperparameters for CartpoleSwingup-RWRL" in err
    assert "not for 'SafePointMass-v0'" in err and "-conf" in err


def test_enjoy_runs_a_trained_agent(trained, capsys):
    argv = ["--algo", "mpac", "--env", ENV, "-f", str(trained), "--no-render", "-n", "30", "--deterministic"]
    assert load_script("enjoy").main(argv) == 0
    assert f"{ENV}_1/{ENV}.zip" in capsys.readouterr().out
