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
