"""A declared reward, vector-reward or cost range is checked against what the env returns, not clipped to."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from script_loader import load_script

import sb3_mpac  # noqa: F401  (registers the envs)
from sb3_mpac import MPAC, MPO

TINY = dict(
    learning_starts=50,
    train_freq=50,
    gradient_steps=2,
    batch_size=16,
    n_action_samples=4,
    policy_kwargs={"net_arch": [8, 8]},
    seed=0,
    device="cpu",
)


class NegatedReward(gym.Wrapper):
    """The reward negated, no range declared: the inner env's (0, 1) no longer holds."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, -float(reward), terminated, truncated, info


class DeclaredNegatedReward(NegatedReward):
    reward_range = (-1.0, 0.0)


class DoubledVectorReward(gym.Wrapper):
    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, "vector_reward": 2.0 * info["vector_reward"]}


class ShiftedCost(gym.Wrapper):
    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, "cost": info["cost"] + 2.0}


def _toy():
    return gym.make("SafePointMass-v0")


def test_undeclared_reward_change_stops_before_the_first_update():
    model = MPO("MlpPolicy", NegatedReward(_toy()), **TINY)
    with pytest.raises(ValueError) as error:
        model.learn(200)
    message = str(error.value)
    for part in ("reward of env index 0", "outside [0, 1]", "reward_range of SafePointMassEnv"):
        assert part in message
    assert "clip_td_targets=False" in message and "reward_range = (low, high)" in message
    assert model._n_updates == 0


def test_a_wrapper_that_declares_its_range_trains():
    model = MPO("MlpPolicy", DeclaredNegatedReward(_toy()), **TINY)
    model.learn(200)
    assert model._n_updates > 0
    assert model._clip_bounds is not None and float(model._clip_bounds[0, 0]) < 0  # the clip uses (-1, 0)


def test_no_declared_range_in_use_means_no_check():
    model = MPO("MlpPolicy", NegatedReward(_toy()), clip_td_targets=False, q_bound_tolerance=None, **TINY)
    model.learn(200)
    assert model._n_updates > 0


def test_vector_reward_outside_its_declared_range():
    model = MPAC("MlpPolicy", DoubledVectorReward(_toy()), **TINY)
    pattern = r"component 1 \('effort'\) of info\['vector_reward'\].*vector_reward_range"
    with pytest.raises(ValueError, match=pattern):
        model.learn(200)
    assert model._n_updates == 0


def test_cost_outside_its_declared_range():
    model = MPAC("MlpPolicy", ShiftedCost(_toy()), **TINY)
    pattern = r"info\['cost'\] of env index 0 is [23], outside \[0, 1\].*cost_range"
    with pytest.raises(ValueError, match=pattern):
        model.learn(200)
    assert model._n_updates == 0


def test_values_on_the_bounds_pass():
    model = MPO("MlpPolicy", _toy(), **TINY)
    model.learn(200)
    buffer = model.replay_buffer
    buffer_values = buffer.vector_rewards[: buffer.pos].ravel()
    assert model._n_updates > 0 and np.all((buffer_values >= 0) & (buffer_values <= 1))


def test_zoo_env_wrapper_that_rescales_the_reward(tmp_path, capsys):
    """RL Zoo path: an ``env_wrapper`` that rescales the reward (gymnasium's NormalizeReward) is refused."""
    argv = ["--algo", "mpo", "--env", "SafePointMass-v0", "-n", "300", "--seed", "0", "-f", str(tmp_path)]
    argv += ["--verbose", "0", "--eval-freq", "-1", "-params", "learning_starts:50", "train_freq:50"]
    argv += ["gradient_steps:2", "batch_size:16", 'policy_kwargs:"dict(net_arch=[8, 8])"']
    argv += ["env_wrapper:'gymnasium.wrappers.NormalizeReward'"]
    with pytest.raises(ValueError, match="reward_range of SafePointMassEnv"):
        load_script("train").main(argv)


def test_vecnormalize_reward_normalization_is_named_as_unused():
    """The critics train on the raw stored rewards (the clip's units): norm_reward is named as unused."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    env = VecNormalize(DummyVecEnv([_toy]), norm_obs=True, norm_reward=True)
    model = MPO("MlpPolicy", env, **TINY)
    with pytest.warns(UserWarning, match="norm_reward=True. has no effect"):
        model.learn(120)
    assert model._n_updates > 0
    stored = model.replay_buffer.vector_rewards[: model.replay_buffer.pos, 0, 0]
    assert stored.min() >= 0 and stored.max() <= 1  # raw, not normalized


def test_the_issues_cartpole_wrapper_reward_minus_cost():
    """The reported case: MPO on the cartpole with reward = -info['cost'] and no declared range."""

    class NegCost(gym.Wrapper):
        def step(self, action):
            obs, _, terminated, truncated, info = self.env.step(action)
            return obs, -float(info["cost"]), terminated, truncated, info

    settings = {**TINY, "learning_starts": 3000}
    model = MPO("MlpPolicy", NegCost(gym.make("CartpoleSwingup-RWRL")), **settings)
    pattern = r"reward of env index 0 is -1, outside \[0, 1\].*reward_range of RWRLEnv"
    with pytest.raises(ValueError, match=pattern):
        model.learn(3000)
    assert model._n_updates == 0
