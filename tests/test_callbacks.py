"""CostEvalCallback: SB3's EvalCallback plus the episode cost (logger key and evaluations.npz)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecEnvWrapper

from sb3_mpac import MPO
from sb3_mpac.evaluation import CostEvalCallback


class EpisodeCostLog(VecEnvWrapper):
    """Per evaluation (evaluate_policy resets first), the info['episode_cost'] of every episode end,
    as (step, env index, cost): EpisodeCostWrapper's sums, independent of the callback's own."""

    def __init__(self, venv):
        super().__init__(venv)
        self.evaluations = []

    def reset(self):
        self.evaluations.append([])
        self._step = 0
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._step += 1
        for i, (info, done) in enumerate(zip(infos, dones, strict=True)):
            if done:
                self.evaluations[-1].append((self._step, i, info["episode_cost"]))
        return obs, rewards, dones, infos


def counted(ends, n_envs, n_episodes):
    """The episodes evaluate_policy counts: env i's first (n_episodes + i) // n_envs, in end order."""
    targets = [(n_episodes + i) // n_envs for i in range(n_envs)]
    seen = [0] * n_envs
    costs = []
    for _, i, cost in sorted(ends):
        if seen[i] < targets[i]:
            costs.append(cost)
            seen[i] += 1
    return costs


def test_eval_costs_are_the_episode_sums_in_the_logger_and_npz(tmp_path):
    # episodes that start inside the hazard (radius 1.45 around the origin, start near (-1, -1)) cost
    # while the mass is there; the untrained policy barely moves it: costs vary between episodes
    env_kwargs = dict(hazard_radius=1.45, max_episode_steps=20)
    eval_env = EpisodeCostLog(make_vec_env("SafePointMass-v0", n_envs=2, seed=1, env_kwargs=env_kwargs))
    model = MPO(
        "MlpPolicy",
        make_vec_env("SafePointMass-v0", n_envs=1, seed=0, env_kwargs=env_kwargs),
        policy_kwargs=dict(net_arch=[16]),
        learning_starts=10**6,
        train_freq=20,
        seed=0,
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = CostEvalCallback(eval_env, eval_freq=40, n_eval_episodes=5, log_path=str(tmp_path), verbose=0)
    model.learn(80, callback=callback)

    expected = [counted(ends, 2, 5) for ends in eval_env.evaluations]
    assert len(expected) == 2 and all(len(e) == 5 for e in expected)
    assert callback.evaluations_costs == expected
    assert len({c for e in expected for c in e}) > 1  # not one value everywhere: the test can tell
    # env 0 ended a 3rd episode while env 1 finished its 3rd: not counted (as evaluate_policy)
    assert all(len(ends) == 6 for ends in eval_env.evaluations)
    saved = np.load(tmp_path / "evaluations.npz")
    np.testing.assert_array_equal(saved["costs"], np.array(expected))
    assert saved["results"].shape == (2, 5) and saved["timesteps"].tolist() == [40, 80]
    rows = pd.read_csv(tmp_path / "progress.csv").dropna(subset=["eval/mean_reward"])
    np.testing.assert_allclose(rows["eval/mean_cost"].to_numpy(), np.mean(expected, axis=1))


def test_an_env_without_cost_evaluates_to_cost_zero(tmp_path):
    env = gym.make("PointMass-v0")
    model = MPO("MlpPolicy", env, policy_kwargs=dict(net_arch=[8]), learning_starts=10**6, train_freq=50)
    eval_env = make_vec_env("PointMass-v0", n_envs=1, seed=0)
    callback = CostEvalCallback(eval_env, eval_freq=50, n_eval_episodes=1, log_path=str(tmp_path))
    model.learn(50, callback=callback)
    assert callback.evaluations_costs == [[0.0]]


def test_selection_key_puts_the_budget_first_then_return_or_cost():
    from sb3_mpac.evaluation.callbacks import selection_key

    assert selection_key(5.0, 10.0, 10.0) > selection_key(500.0, 10.5, 10.0)  # at B is within
    assert selection_key(6.0, 0.0, 10.0) > selection_key(5.0, 9.0, 10.0)  # within: by return
    assert selection_key(0.0, 11.0, 10.0) > selection_key(900.0, 12.0, 10.0)  # over: cheapest first


def _marked_selection(tmp_path, results):
    """Feed (return, cost) evaluations to a callback's selection, marking the policy k before the k-th."""
    import torch as th

    env = make_vec_env("PointMass-v0", n_envs=1, seed=0)
    model = MPO("MlpPolicy", env, policy_kwargs=dict(net_arch=[8]), learning_starts=10**6)
    model.set_logger(configure(str(tmp_path / "log"), ["csv"]))
    callback = CostEvalCallback(env, best_model_save_path=str(tmp_path), cost_limit=10, verbose=0)
    callback.init_callback(model)
    marker = next(model.policy.parameters())
    picked = []
    for k, (mean_return, mean_cost) in enumerate(results):
        with th.no_grad():
            marker.fill_(float(k))
        callback.num_timesteps = 100 * (k + 1)
        callback._select(mean_return, mean_cost)
        saved = MPO.load(tmp_path / "best_feasible_model.zip", device="cpu")
        picked.append(int(next(saved.policy.parameters()).flatten()[0].item()))
    return callback, picked


def test_best_feasible_model_is_the_best_evaluation_within_the_budget(tmp_path):
    # over B (cheapest kept until one is within), then within B (highest return, the first of a tie)
    results = [(50, 30), (20, 15), (60, 40), (5, 8), (40, 12), (30, 10), (30, 2), (10, 0)]
    callback, picked = _marked_selection(tmp_path, results)
    assert picked == [0, 1, 1, 3, 3, 5, 5, 5]
    assert (callback.best_feasible_return, callback.best_feasible_cost) == (30, 10)
    assert callback.best_feasible_timestep == 600


def test_best_feasible_evaluation_reads_what_the_callback_picked_during_training(tmp_path):
    import torch as th

    from sb3_mpac.evaluation.callbacks import best_feasible_evaluation

    env_kwargs = dict(hazard_radius=1.45, max_episode_steps=20)
    eval_env = make_vec_env("SafePointMass-v0", n_envs=1, seed=1, env_kwargs=env_kwargs)
    env = make_vec_env("SafePointMass-v0", n_envs=1, seed=0, env_kwargs=env_kwargs)
    model = MPO(
        "MlpPolicy", env, policy_kwargs=dict(net_arch=[16]), learning_starts=20, train_freq=20, seed=0
    )
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = CostEvalCallback(
        eval_env, eval_freq=20, n_eval_episodes=2, log_path=str(tmp_path), best_model_save_path=str(tmp_path)
    )
    model.learn(200, callback=callback)
    first = model
    costs = np.load(tmp_path / "evaluations.npz")["costs"].mean(axis=1)
    returns = np.load(tmp_path / "evaluations.npz")["results"].mean(axis=1)
    limit = float(np.median(costs))  # the budget: some evaluations are within it, some over
    within = [i for i in range(len(costs)) if costs[i] <= limit]
    assert 0 < len(within) < len(costs)
    best = max(within, key=lambda i: (returns[i], -i))
    chosen = best_feasible_evaluation(tmp_path / "evaluations.npz", limit)
    assert chosen["timestep"] == 20 * (best + 1) and chosen["within_budget"]
    assert chosen["mean_cost"] == costs[best] and chosen["mean_return"] == returns[best]
    # the same run with the budget given to the callback keeps that evaluation's timestep
    model = MPO(
        "MlpPolicy",
        make_vec_env("SafePointMass-v0", n_envs=1, seed=0, env_kwargs=env_kwargs),
        policy_kwargs=dict(net_arch=[16]),
        learning_starts=20,
        train_freq=20,
        seed=0,
    )
    model.set_logger(configure(str(tmp_path / "again"), ["csv"]))
    eval_env = make_vec_env("SafePointMass-v0", n_envs=1, seed=1, env_kwargs=env_kwargs)
    callback = CostEvalCallback(eval_env, eval_freq=20, n_eval_episodes=2, cost_limit=limit, verbose=0)
    model.learn(200, callback=callback)
    assert callback.best_feasible_timestep == chosen["timestep"]
    assert callback.best_feasible_cost == costs[best]
    # and the selection leaves the training as it was: the same final policy
    for a, b in zip(first.policy.parameters(), model.policy.parameters(), strict=True):
        assert th.equal(a, b)


def test_a_cost_limit_that_is_not_a_budget_is_refused():
    import pytest

    env = make_vec_env("PointMass-v0", n_envs=1, seed=0)
    for bad in (-1.0, float("nan"), "100", True):
        with pytest.raises(ValueError, match=r"cost_limit=.*expected a finite number >= 0"):
            CostEvalCallback(env, cost_limit=bad)
