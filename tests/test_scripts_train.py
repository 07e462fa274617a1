"""scripts/train.py (the RL Zoo's training with sb3_mpac's algorithms) and scripts/enjoy.py, end to end."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from script_loader import load_script

import sb3_mpac
from sb3_mpac.envs import RWRL_IDS, dr_perturb_spec
from sb3_mpac.zoo import ZOO_ALGO_NAMES, algo_class, hyperparams_file

ENV = "CartpoleSwingup-RWRL"
TOY_IDS = ("SafePointMass-v0", "PointMass-v0")
EVAL_2_AT_150 = ["--eval-freq", "150", "--eval-episodes", "2"]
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
    "mpac_paper": dict(
        robust=True,
        safety="crpo",
        weighting="influence",
        use_vector_reward=True,
        e_step="composite",
        influence_normalize=False,
        constraint_states="replay",
    ),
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
    class_names = {"dr": "MPO", "vdsafe": "VDSafe", "mpac_paper": "MPACPaper"}
    assert cls is getattr(sb3_mpac, class_names.get(algo, algo.upper()))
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
        assert sorted(entries) == sorted([*RWRL_IDS, *TOY_IDS]), algo
        for env_id, hp in entries.items():
            if env_id in TOY_IDS:
                continue
            assert hp["n_timesteps"] == 500_000 and hp["batch_size"] == 256 and hp["gamma"] == 0.99
            assert hp["learning_rate"] == 3.0e-4 and hp["learning_starts"] == 10_000 and hp["tau"] == 0.005
            assert hp["train_freq"] == 3000 and hp["gradient_steps"] == -1 and hp["buffer_size"] == 1_000_000
            assert eval(hp["policy_kwargs"]) == {"net_arch": [256, 256, 256]}
            assert hp["n_action_samples"] == 20 and hp["kl_epsilon"] == 0.1
            if algo == "dr":
                assert hp["env_kwargs"] == {"perturb_spec": dr_perturb_spec(env_id)}
            else:
                assert "env_kwargs" not in hp


def test_yaml_files_hold_small_fast_settings_for_the_toy_envs():
    for algo in ZOO_ALGO_NAMES:
        entries = yaml.safe_load(hyperparams_file(algo).read_text())
        cartpole = entries[ENV]
        for env_id in TOY_IDS:
            hp = entries[env_id]
            assert eval(hp["policy_kwargs"]) == {"net_arch": [64, 64]}, (algo, env_id)
            assert (hp["n_timesteps"], hp["learning_starts"], hp["train_freq"], hp["gradient_steps"]) == (
                10_000,
                1000,
                100,
                50,
            )
            assert hp["gamma"] == (0.9 if env_id == "PointMass-v0" else 0.95)
            assert "env_kwargs" not in hp  # no physical parameter to randomize, even for dr
            # the method's own options are those of its RWRL entries (cost_limit scaled to 100 steps)
            assert set(cartpole) - set(hp) <= {"env_kwargs"}, algo
            for key in ("use_vector_reward", "robust", "safety", "reward_risks", "weighting", "cost_risk"):
                assert hp.get(key) == cartpole.get(key), (algo, env_id, key)
            if "cost_limit" in cartpole:
                assert hp["cost_limit"] == 10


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
    assert train.main(["--algo", "dr", "--env", "Pendulum-v1", "-f", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "dr.yml has hyperparameters for CartpoleSwingup-RWRL" in err and "SafePointMass-v0" in err
    assert "not for 'Pendulum-v1'" in err and "-conf" in err


def test_enjoy_runs_a_trained_agent(trained, capsys):
    argv = ["--algo", "mpac", "--env", ENV, "-f", str(trained), "--no-render", "-n", "30", "--deterministic"]
    assert load_script("enjoy").main(argv) == 0
    assert f"{ENV}_1/{ENV}.zip" in capsys.readouterr().out


def train_toy(log_folder: Path, algo: str, env_id: str, extra: list[str], n_timesteps: int = 300) -> None:
    argv = ["--algo", algo, "--env", env_id, "-n", str(n_timesteps), "--seed", "0", "-f", str(log_folder)]
    argv += ["--verbose", "1", *extra, "-params", *TINY]
    assert load_script("train").main(argv) == 0


@pytest.mark.parametrize("env_id", TOY_IDS)
def test_train_accepts_the_toy_envs(tmp_path, env_id):
    train_toy(tmp_path, "mpac", env_id, ["--eval-freq", "-1"], n_timesteps=200)
    model = algo_class("mpac").load(tmp_path / "mpac" / f"{env_id}_1" / f"{env_id}.zip")
    assert model.num_timesteps == 200 and model.gamma == (0.9 if env_id == "PointMass-v0" else 0.95)


def test_cost_in_monitor_csv_evaluations_and_enjoy(tmp_path, capsys):
    import numpy as np
    import pandas as pd

    # a hazard over the whole square: every step costs 1, every 100-step episode 100
    env_kwargs = ["--env-kwargs", "hazard_radius:3.0"]
    train_toy(tmp_path, "crpo", "SafePointMass-v0", EVAL_2_AT_150 + env_kwargs)
    out = capsys.readouterr().out
    run = tmp_path / "crpo" / "SafePointMass-v0_1"
    monitor = pd.read_csv(run / "0.monitor.csv", skiprows=1)
    assert list(monitor.columns) == ["r", "l", "t", "episode_cost", "episode_violations_hazard_and_speed"]
    assert monitor["l"].tolist() == [100, 100, 100] and monitor["episode_cost"].tolist() == [100.0] * 3
    assert monitor["episode_violations_hazard_and_speed"].tolist() == [100] * 3
    evaluations = np.load(run / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [150, 300]
    assert evaluations["costs"].tolist() == [[100.0, 100.0], [100.0, 100.0]]
    assert evaluations["results"].shape == (2, 2)
    # eval/mean_cost is in the logger's table of each evaluation, with eval/mean_reward
    tables = [t for t in re.findall(r"-{10,}\n(.*?)\n-{10,}", out, re.S) if "mean_reward" in t]
    assert len(tables) == 2 and all(re.search(r"mean_cost +\| 100", t) for t in tables), out
    assert out.count("Episode cost: 100.00 +/- 0.00") == 2
    # the constrained selection's budget is the run's cost_limit (10 per 100-step episode in crpo.yml):
    # both evaluations are over it, so the cheaper (the first, at equal cost) is kept
    assert (run / "best_feasible_model.zip").is_file() and out.count("New best feasible:") == 1
    assert "over (none within yet) B=10" in out

    argv = ["--algo", "crpo", "--env", "SafePointMass-v0", "-f", str(tmp_path), "-n", "250", *env_kwargs]
    assert load_script("enjoy").main(argv) == 0  # no --no-render: the default works headless
    out = capsys.readouterr().out
    assert "Running without rendering" in out and "scripts/record_video.py --algo crpo" in out
    assert out.count("Episode Cost: 100.00") == 2 and "Mean cost: 100.00 +/- 0.00" in out
    assert out.index("Mean reward:") < out.index("Mean cost:")


def test_a_failed_run_leaves_no_folder_and_enjoy_skips_folders_without_a_model(tmp_path, capsys):
    train = load_script("train")
    env_id = "SafePointMass-v0"
    argv = ["--algo", "mpo", "--env", env_id, "-n", "100", "-f", str(tmp_path), "--eval-freq", "-1"]
    # the model refuses the risk spec after the Zoo made the run folder: the folder goes
    with pytest.raises(ValueError, match="Invalid risk spec 'cvar_2'"):
        train.main([*argv, "-params", *TINY, "reward_risks:'cvar_2'"])
    assert "Removed" in capsys.readouterr().err
    assert not (tmp_path / "mpo" / f"{env_id}_1").exists()
    train_tiny_run = [*argv, "--verbose", "0", "-params", *TINY]
    assert train.main(train_tiny_run) == 0
    assert (tmp_path / "mpo" / f"{env_id}_1" / f"{env_id}.zip").is_file()  # the failed run took no number
    # a later folder without a model (a run that died after it wrote episodes, or is still going)
    unfinished = tmp_path / "mpo" / f"{env_id}_2"
    (unfinished / env_id).mkdir(parents=True)
    (unfinished / "0.monitor.csv").write_text('#{"t_start": 0}\nr,l,t\n1.0,100,0.1\n')
    enjoy = load_script("enjoy")
    assert enjoy.main(["--algo", "mpo", "--env", env_id, "-f", str(tmp_path), "-n", "10"]) == 0
    out = capsys.readouterr().out
    assert f"Skipping {env_id}_2" in out and f"{env_id}_1/{env_id}.zip" in out
    # no run with the asked model: a clear error, not the Zoo's assertion
    assert enjoy.main(["--algo", "mpo", "--env", env_id, "-f", str(tmp_path), "--load-best"]) == 2
    err = capsys.readouterr().err
    assert "no run folder" in err and "best_model.zip" in err and "scripts/train.py --algo mpo" in err


def test_remove_empty_run_keeps_a_folder_with_results(tmp_path):
    from sb3_mpac.zoo import remove_empty_run

    def make_run(name: str, extra: dict[str, str]) -> Path:
        run = tmp_path / name
        (run / "Env").mkdir(parents=True)
        (run / "Env" / "config.yml").write_text("a: 1\n")
        (run / "0.monitor.csv").write_text('#{"t_start": 0}\nr,l,t\n')
        for file, text in extra.items():
            (run / file).write_text(text)
        return run

    empty = make_run("empty", {})
    assert remove_empty_run(empty) and not empty.exists()
    for name, extra in {
        "model": {"rl_model_100_steps.zip": "zip"},
        "episodes": {"1.monitor.csv": '#{"t_start": 0}\nr,l,t\n1.0,100,0.1\n'},
        "evaluations": {"evaluations.npz": "npz"},
    }.items():
        run = make_run(name, extra)
        assert not remove_empty_run(run) and run.is_dir(), name
    assert not remove_empty_run(tmp_path / "missing")


def test_params_values_that_the_zoo_cannot_evaluate_say_how_to_quote(tmp_path, capsys):
    train = load_script("train")
    argv = ["--algo", "mpac", "--env", "SafePointMass-v0", "-f", str(tmp_path), "-n", "100"]
    assert train.main([*argv, "-params", "batch_size:32", "reward_risks:cvar_2"]) == 2
    err = capsys.readouterr().err
    assert "-params reward_risks:cvar_2" in err and "NameError: name 'cvar_2' is not defined" in err
    assert "reward_risks:\"'cvar_2'\"" in err  # how to quote it
    assert train.main([*argv, "--env-kwargs", "hazard_radius:big"]) == 2
    assert "--env-kwargs hazard_radius:big" in capsys.readouterr().err
    assert train.main([*argv, "-params", "batch_size"]) == 2
    assert "expected key:value" in capsys.readouterr().err
    assert not (tmp_path / "mpac").exists()  # refused before the Zoo made anything
    assert train.dict_items(["-params", "a:1", "b:-1", "-1", "--seed", "3", "--env-kwargs=c:'x'"]) == [
        ("-params", "a:1"),
        ("-params", "b:-1"),
        ("-params", "-1"),
        ("--env-kwargs", "c:'x'"),
    ]


def test_pop_flag_takes_either_spelling_and_says_when_a_value_is_missing():
    train = load_script("train")
    argv = ["--algo", "mpo", "--snapshot-freq", "500", "-n", "10"]
    assert train.pop_flag(argv, "--snapshot-freq") == "500" and argv == ["--algo", "mpo", "-n", "10"]
    argv = ["--resume=logs/x/snapshot.pkl", "--algo", "mpo"]
    assert train.pop_flag(argv, "--resume") == "logs/x/snapshot.pkl" and argv == ["--algo", "mpo"]
    assert train.pop_flag(argv, "--resume") is None and argv == ["--algo", "mpo"]
    with pytest.raises(ValueError, match="--snapshot-freq needs a value"):
        train.pop_flag(["--algo", "mpo", "--snapshot-freq"], "--snapshot-freq")


def test_eval_cost_limit_is_a_budget(tmp_path, capsys):
    train = load_script("train")
    assert train.eval_cost_limit(None) is None and train.eval_cost_limit("25") == 25.0  # (None: the run's)
    for bad in ("-3", "nan", "ten"):
        argv = ["--algo", "mpo", "--env", "PointMass-v0", "-f", str(tmp_path), "--eval-cost-limit", bad]
        assert train.main(argv) == 2
        assert f"--eval-cost-limit {bad!r}: expected a finite number >= 0" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before the Zoo made a run folder


def test_eval_cost_limit_without_evaluations_says_it_selects_nothing(tmp_path, capsys):
    argv = ["--eval-freq", "-1", "--eval-cost-limit", "50"]
    train_toy(tmp_path, "mpo", "PointMass-v0", argv, n_timesteps=100)
    assert "--eval-freq -1 makes none: no best_feasible_model.zip" in capsys.readouterr().err
    assert not list(tmp_path.rglob("best_feasible_model.zip"))


def test_selection_budget_is_the_runs_cost_limit():
    from sb3_mpac.common.arguments import HyperparameterError
    from sb3_mpac.zoo import selection_budget

    assert selection_budget({"cost_limit": 10}) == 10.0  # e.g. the toy tasks' budget per 100-step episode
    assert selection_budget({"learning_rate": 1e-3}) == 100.0  # a method without a budget: the RWRL one
    for bad in (-1.0, float("nan"), "ten"):
        with pytest.raises(HyperparameterError, match=r"cost_limit must be a finite number >= 0.*got"):
            selection_budget({"cost_limit": bad})
