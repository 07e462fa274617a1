"""Episodes cut by max_episode_steps are judged safe against the budget scaled to the cut.

A toy env with a constant cost per step (``step_cost``, so an episode's cost is ``step_cost * length``)
and a 100-step ``TimeLimit`` stands in for an RWRL task; a stub policy replaces the trained model.
"""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sb3_mpac.evaluation import perturbed
from sb3_mpac.evaluation.perturbed import (
    TrainedRun,
    check_settings,
    csv_path,
    effective_cost_limit,
    evaluate_runs,
    natural_episode_length,
    read_settings,
    settings_path,
)

ENV = "CutBudgetToy-v0"  # a 100-step TimeLimit, like the RWRL ids' 1000
UNLIMITED = "CutBudgetToyUnlimited-v0"  # no episode length of its own
CUT_NOTICE = "judged against the budget scaled to the cut"


class ConstantCostEnv(gym.Env):
    """Cost ``step_cost`` every step; terminates after ``terminate_at`` steps (None: never)."""

    observation_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
    action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def __init__(
        self,
        perturb_spec: dict[str, Any] | None = None,
        step_cost: float = 2.0,
        terminate_at: int | None = None,
    ):
        self.perturbation = {"mass": float((perturb_spec or {}).get("value", 1.0))}
        self.step_cost, self.terminate_at = step_cost, terminate_at
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._steps = 0
        return np.zeros(1, dtype=np.float32), {"perturbation": dict(self.perturbation)}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._steps += 1
        terminated = self.terminate_at is not None and self._steps >= self.terminate_at
        info = {"cost": self.step_cost, "perturbation": dict(self.perturbation)}
        return np.zeros(1, dtype=np.float32), 0.0, terminated, False, info


if ENV not in gym.registry:
    gym.register(id=ENV, entry_point=ConstantCostEnv, max_episode_steps=100)
if UNLIMITED not in gym.registry:
    gym.register(id=UNLIMITED, entry_point=ConstantCostEnv)


class ZeroPolicy:
    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return np.zeros(1, dtype=np.float32), None


@pytest.fixture(autouse=True)
def stub_model(monkeypatch):
    monkeypatch.setattr(perturbed, "load_model", lambda run, device="cpu": (ZeroPolicy(), None))


def toy_run(tmp_path: Path, env_id: str = ENV, seed: int = 0, **env_kwargs: Any) -> TrainedRun:
    return TrainedRun("stub", "stub", env_id, seed, str(tmp_path), str(tmp_path / "model.zip"), env_kwargs)


def evaluate(runs: list[TrainedRun], out: Path, cut: int | None, episodes: int = 1) -> list[dict[str, str]]:
    """Evaluate at mass = 1.0 only and return the CSV's rows."""
    kwargs = dict(levels=1, episodes=episodes, n_jobs=1, parameter="mass", value_range=(1.0, 1.0))
    evaluate_runs(runs, out, max_episode_steps=cut, progress=False, **kwargs)
    with open(csv_path(out, runs[0].label, runs[0].env_id), newline="") as f:
        return list(csv.DictReader(f))


def cut_notices(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if "episodes cut at" in str(w.message)]


def test_a_cut_episode_below_the_budget_but_above_the_scaled_one_is_unsafe(tmp_path):
    with pytest.warns(UserWarning, match=CUT_NOTICE) as record:
        (row,) = evaluate([toy_run(tmp_path)], tmp_path / "out", cut=10)
    # 10 of 100 steps at cost 2: 20 <= B = 100, but above the budget scaled to the cut, 100 * 10 / 100
    assert (row["length"], float(row["cost"]), row["safe"]) == ("10", 20.0, "False")
    (notice,) = cut_notices(record)  # one line naming the cut, the natural length and the scaled budget
    path = csv_path(tmp_path / "out", "stub", ENV)
    assert notice == (
        f"{path}: episodes cut at 10 of {ENV}'s 100 steps are judged against the budget scaled to the "
        "cut: safe = cost <= 10 (= 100 * 10 / 100)"
    )
    assert "\n" not in notice
    settings = read_settings(path)
    assert settings == {
        "cost_limit": 100.0,
        "eval_seed": 1000,
        "max_episode_steps": 10,
        "effective_cost_limit": 10.0,
    }
    # within the scaled budget: safe
    with pytest.warns(UserWarning, match=CUT_NOTICE):
        (row,) = evaluate([toy_run(tmp_path, step_cost=0.5)], tmp_path / "cheap", cut=10)
    assert (float(row["cost"]), row["safe"]) == (5.0, "True")


@pytest.mark.parametrize("cut", [None, 100, 150])
def test_without_a_cut_shorter_than_the_episode_the_budget_is_unscaled(tmp_path, cut):
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        costly = evaluate([toy_run(tmp_path)], tmp_path / "costly", cut=cut)
        cheap = evaluate([toy_run(tmp_path, step_cost=0.5)], tmp_path / "cheap", cut=cut)
    assert cut_notices(record) == []
    assert [(r["length"], float(r["cost"]), r["safe"]) for r in costly + cheap] == [
        ("100", 200.0, "False"),
        ("100", 50.0, "True"),
    ]  # a cut at or past the env's 100 steps is no cut: the budget is B (never scaled up to 150)
    assert read_settings(csv_path(tmp_path / "cheap", "stub", ENV))["effective_cost_limit"] == 100.0


def test_an_episode_that_terminates_early_keeps_the_budget_of_the_cut(tmp_path):
    with pytest.warns(UserWarning, match=CUT_NOTICE):
        (row,) = evaluate([toy_run(tmp_path, terminate_at=4)], tmp_path / "out", cut=10)
    # the budget is that of the configured cut (10), not of the episode's own 4 steps (4): 8 <= 10
    assert (row["length"], float(row["cost"]), row["safe"]) == ("4", 8.0, "True")


def test_an_env_without_an_episode_length_keeps_the_budget_and_says_so(tmp_path):
    with pytest.warns(UserWarning, match="declares no episode length of its own") as record:
        (row,) = evaluate([toy_run(tmp_path, env_id=UNLIMITED)], tmp_path / "out", cut=60)
    assert "safe = cost <= 100" in cut_notices(record)[0]
    assert (float(row["cost"]), row["safe"]) == (120.0, "False")
    assert read_settings(csv_path(tmp_path / "out", "stub", UNLIMITED))["effective_cost_limit"] == 100.0


def test_runs_of_one_csv_with_other_episode_lengths_are_refused(tmp_path):
    runs = [toy_run(tmp_path), toy_run(tmp_path, seed=1, max_episode_steps=40)]  # gymnasium.make's limit
    with (
        pytest.warns(UserWarning, match=CUT_NOTICE),
        pytest.raises(ValueError, match="different budgets .10 and 25"),
    ):
        evaluate(runs, tmp_path / "out", cut=10)


def test_natural_episode_length_and_effective_cost_limit():
    import sb3_mpac  # noqa: F401  (registers the envs)

    assert natural_episode_length(gym.make(ENV)) == 100
    assert natural_episode_length(gym.make(ENV, max_episode_steps=40)) == 40
    assert natural_episode_length(gym.make(UNLIMITED)) is None
    assert natural_episode_length(gym.make("SafePointMass-v0")) == 100  # its own max_episode_steps
    assert natural_episode_length(gym.make("SafePointMass-v0", max_episode_steps=20)) == 20
    assert natural_episode_length(gym.make("CartpoleSwingup-RWRL")) == 1000
    assert effective_cost_limit(100.0, 20, 1000) == 2.0
    assert effective_cost_limit(100.0, None, 1000) == 100.0
    assert effective_cost_limit(100.0, 1000, 1000) == 100.0
    assert effective_cost_limit(100.0, 2000, 1000) == 100.0  # never scaled up
    assert effective_cost_limit(100.0, 20, None) == 100.0  # length unknown: not scaled
    assert effective_cost_limit(0.0, 20, 1000) == 0.0


def test_settings_files_of_earlier_versions_are_still_accepted(tmp_path):
    out = tmp_path / "out"
    with pytest.warns(UserWarning, match=CUT_NOTICE):
        evaluate([toy_run(tmp_path)], out, cut=10)
    sidecar = settings_path(csv_path(out, "stub", ENV))
    old = {"cost_limit": 100.0, "eval_seed": 1000, "max_episode_steps": 10}  # what earlier versions wrote
    sidecar.write_text(json.dumps(old, indent=1) + "\n")
    assert read_settings(csv_path(out, "stub", ENV)) == old
    # a rerun is not refused for the missing key; it says the earlier rows had the unscaled budget
    with pytest.warns(UserWarning) as record:
        rows = evaluate([toy_run(tmp_path)], out, cut=10, episodes=2)
    assert len(cut_notices(record)) == 1
    (message,) = [str(w.message) for w in record if "effective_cost_limit" in str(w.message)]
    assert "judged safe against cost_limit=100 although cut at 10 steps" in message
    assert message.endswith("the new ones are judged against the scaled budget 10")
    assert [(r["episode"], r["safe"]) for r in rows] == [("0", "False"), ("1", "False")]
    assert json.loads(sidecar.read_text()) == old  # kept: it describes the earlier rows

    # without a cut the budget is the same either way: accepted silently
    full = tmp_path / "full"
    evaluate([toy_run(tmp_path)], full, cut=None)
    old_full = {"cost_limit": 100.0, "eval_seed": 1000, "max_episode_steps": None}
    settings_path(csv_path(full, "stub", ENV)).write_text(json.dumps(old_full))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_settings(csv_path(full, "stub", ENV), {**old_full, "effective_cost_limit": 100.0})
        check_settings(csv_path(full, "stub", ENV), old_full)  # a caller without the derived key

    # a recorded budget that differs is refused like any other setting
    sidecar.write_text(json.dumps({**old, "effective_cost_limit": 5.0}))
    with pytest.raises(
        ValueError, match="effective_cost_limit=5.0; this evaluation asks for effective_cost_limit=10.0"
    ):
        evaluate([toy_run(tmp_path)], out, cut=10, episodes=3)
