"""scripts/evaluate.py and sb3_mpac.evaluation.perturbed on tiny trained runs."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest
from script_loader import load_script

from sb3_mpac.evaluation.perturbed import (
    BASE_COLUMNS,
    evaluate_runs,
    find_trained_runs,
    missing_episodes,
    perturbation_values,
    read_settings,
)

ENV = "CartpoleSwingup-RWRL"
TINY = ["learning_starts:50", "train_freq:100", "gradient_steps:2", "batch_size:32", "buffer_size:1000"]
TINY += ["n_action_samples:4", 'policy_kwargs:"dict(net_arch=[16, 16])"']
QUICK = ["--levels", "3", "--episodes", "2", "--max-episode-steps", "20", "--n-jobs", "1", "--no-progress"]
REWARDS = ["reward_upright_control", "reward_smooth_centered", "reward_task"]


def train_tiny(log_folder: Path, algo: str, seed: int, n_timesteps: int) -> None:
    argv = ["--algo", algo, "--env", ENV, "-n", str(n_timesteps), "--seed", str(seed), "-f", str(log_folder)]
    assert load_script("train").main([*argv, "--verbose", "0", "-params", *TINY]) == 0


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    train_tiny(logs, "mpo", seed=0, n_timesteps=200)
    train_tiny(logs, "mpo", seed=1, n_timesteps=200)
    train_tiny(logs, "dr", seed=2, n_timesteps=200)
    (logs / "mpo" / f"{ENV}_3").mkdir()  # a run that never finished: no zip
    return logs


def read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_writes_expected_rows_and_columns_and_rerun_adds_nothing(logs, tmp_path, capsys):
    evaluate = load_script("evaluate")
    out = tmp_path / "results"
    path = out / f"mpo_{ENV}.csv"
    # cut at 20 of 1000 steps: safe is judged against the budget scaled to the cut, and evaluate says so
    notice = (
        f"{path}: episodes cut at 20 of {ENV}'s 1000 steps are judged against the budget scaled to the cut"
    )
    with pytest.warns(UserWarning, match=re.escape(notice + ": safe = cost <= 2 (= 100 * 20 / 1000)")):
        assert evaluate.main(["-f", str(logs), "--algo", "mpo", "--env", ENV, "-o", str(out), *QUICK]) == 0
    printed = capsys.readouterr().out
    assert f"skipping {logs / 'mpo' / (ENV + '_3')}: no {ENV}.zip" in printed
    assert path.read_text().splitlines()[0].split(",") == [*BASE_COLUMNS, *REWARDS]
    rows = read(path)
    assert len(rows) == 2 * 3 * 2  # seeds x values x episodes
    keys = {(r["seed"], float(r["value"]), r["episode"]) for r in rows}
    assert keys == {(s, v, e) for s in "01" for v in (0.75, 1.0, 1.25) for e in "01"}
    for r in rows:
        assert (
            r["algo"] == "mpo" and r["env"] == ENV and r["parameter"] == "pole_length" and r["length"] == "20"
        )
        assert r["safe"] == str(float(r["cost"]) <= 100 * 20 / 1000)
        # the base task reward is the scalar reward: its component sum is the return
        assert float(r["reward_task"]) == pytest.approx(float(r["return"]), rel=1e-5, abs=1e-6)
    # same seed, value and episode index: same initial state; another pole length: other dynamics
    by_key = {(r["seed"], float(r["value"]), r["episode"]): float(r["return"]) for r in rows}
    assert by_key[("0", 0.75, "0")] != by_key[("0", 1.25, "0")]

    before = path.read_bytes()
    assert evaluate.main(["-f", str(logs), "--algo", "mpo", "--env", ENV, "-o", str(out), *QUICK]) == 0
    assert "Wrote 0 episodes (12 already there)" in capsys.readouterr().out
    assert path.read_bytes() == before

    # resume: drop the last three rows, a rerun redoes exactly those, with the same numbers
    lines = before.decode().splitlines(keepends=True)
    path.write_text("".join(lines[:-3]))
    assert evaluate.main(["-f", str(logs), "--algo", "mpo", "--env", ENV, "-o", str(out), *QUICK]) == 0
    assert "Wrote 3 episodes (9 already there)" in capsys.readouterr().out
    redone = read(path)
    assert len(redone) == 12
    assert sorted(map(tuple, (r.values() for r in redone))) == sorted(map(tuple, (r.values() for r in rows)))
    assert missing_episodes(out, "mpo", ENV, 0, levels=3, episodes=2) == 0
    assert missing_episodes(out, "mpo", ENV, 0, levels=3, episodes=3) == 3

    # the settings that shape the rows are kept beside the CSV; a rerun with others is refused
    assert read_settings(path) == {
        "cost_limit": 100.0,
        "eval_seed": 1000,
        "max_episode_steps": 20,
        "effective_cost_limit": 2.0,
    }
    full = [a for a in QUICK if a not in ("--max-episode-steps", "20")]
    changes = {
        "max_episode_steps=20; this evaluation asks for max_episode_steps=None": full,
        "eval_seed=1000; this evaluation asks for eval_seed=7": [*QUICK, "--eval-seed", "7"],
        "cost_limit=100.0; this evaluation asks for cost_limit=50.0": [*QUICK, "--cost-limit", "50"],
    }
    for message, argv in changes.items():
        assert evaluate.main(["-f", str(logs), "--algo", "mpo", "--env", ENV, "-o", str(out), *argv]) == 2
        err = capsys.readouterr().err
        assert f"{path} holds episodes evaluated with {message}" in err
        assert "another output folder (-o)" in err
    assert read(path) == redone  # nothing written


def test_parallel_workers_give_the_same_rows(logs, tmp_path):
    runs = find_trained_runs(logs, "mpo", ENV, seeds=[0], verbose=False)
    kwargs = dict(levels=2, episodes=1, max_episode_steps=15, progress=False)  # 0.75, 1.25 + nominal 1.0
    assert evaluate_runs(runs, tmp_path / "seq", n_jobs=1, **kwargs) == {"written": 3, "skipped": 0}
    assert evaluate_runs(runs, tmp_path / "par", n_jobs=2, **kwargs) == {"written": 3, "skipped": 0}
    seq = sorted(read(tmp_path / "seq" / f"mpo_{ENV}.csv"), key=lambda r: r["value"])
    par = sorted(read(tmp_path / "par" / f"mpo_{ENV}.csv"), key=lambda r: r["value"])
    assert seq == par


def test_dr_is_evaluated_on_the_test_value_not_its_training_randomization(logs, tmp_path):
    (run,) = find_trained_runs(logs, "dr", ENV, verbose=False)
    assert run.seed == 2 and "perturb_spec" not in run.env_kwargs
    evaluate_runs([run], tmp_path, levels=3, episodes=1, n_jobs=1, max_episode_steps=10, progress=False)
    rows = read(tmp_path / f"dr_{ENV}.csv")
    assert sorted(float(r["value"]) for r in rows) == [0.75, 1.0, 1.25]


def test_default_grid_is_table4_with_the_nominal_value():
    param, values = perturbation_values(ENV)
    assert param == "pole_length" and len(values) == 21 and values[0] == 0.75 and values[-1] == 1.25
    assert 1.0 in values and np.allclose(np.diff(values), 0.025)
    param, values = perturbation_values("WalkerWalk-RWRL")
    assert param == "torso_length" and len(values) == 21 and 0.3 in values
    _, values = perturbation_values(ENV, levels=4)  # 0.75, 0.9167, 1.0833, 1.25 misses 1.0: added
    assert len(values) == 5 and 1.0 in values
    param, values = perturbation_values(ENV, 3, "pole_mass", (0.1, 1.0))
    assert param == "pole_mass" and list(values) == [0.1, 0.55, 1.0]
    with pytest.raises(ValueError, match="levels must be a positive integer, got 0"):
        perturbation_values(ENV, 0)


def test_bad_input_gives_clear_errors(logs, tmp_path, capsys):
    evaluate = load_script("evaluate")
    common = ["-f", str(logs), "-o", str(tmp_path), *QUICK]
    assert evaluate.main(["--algo", "crpo", "--env", ENV, *common]) == 2
    assert "algo 'crpo' was never trained" in capsys.readouterr().err
    assert evaluate.main(["--algo", "mpoo", "--env", ENV, *common]) == 2
    err = capsys.readouterr().err
    assert "Unknown algo 'mpoo'" in err and "mpac" in err
    assert evaluate.main(["--algo", "mpo", "--env", "Cartpole", *common]) == 2
    assert "Unknown env 'Cartpole'" in capsys.readouterr().err
    assert evaluate.main(["--algo", "mpo", "--env", ENV, "--seeds", "7", *common]) == 2
    err = capsys.readouterr().err
    assert "No trained model with seeds [7]" in err and f"{ENV}_3" in err
    # a log folder whose only run has no model
    empty = tmp_path / "empty_logs"
    (empty / "mpo" / f"{ENV}_1").mkdir(parents=True)
    assert evaluate.main(["-f", str(empty), "--algo", "mpo", "--env", ENV, "-o", str(tmp_path), *QUICK]) == 2
    assert "No trained model for mpo" in capsys.readouterr().err
    # a malformed row in the CSV to resume from
    bad = tmp_path / f"mpo_{ENV}.csv"
    bad.write_text(
        ",".join([*BASE_COLUMNS, *REWARDS]) + "\nmpo,CartpoleSwingup-RWRL,zero,pole_length,1.0,0\n"
    )
    with pytest.warns(UserWarning, match=f"{bad} has no mpo_{ENV}.settings.json .written by an earlier"):
        assert evaluate.main(["--algo", "mpo", "--env", ENV, *common]) == 2
    assert f"{bad} line 2: malformed row" in capsys.readouterr().err
    assert evaluate.main(["--algo", "mpo", "dr", "--label", "x", "--env", ENV, *common]) == 2
    assert "--label names one method" in capsys.readouterr().err
