"""MultiObjectiveReplayBuffer: stores and samples vector rewards and costs; rejects bad input."""

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_mpac.common.buffers import MultiObjectiveReplayBuffer, MultiObjectiveReplayBufferSamples

OBS = spaces.Box(-10, 10, (3,), np.float32)
ACT = spaces.Box(-1, 1, (2,), np.float32)


def make_buffer(reward_dim=2, n_envs=1, **kwargs):
    return MultiObjectiveReplayBuffer(
        64, OBS, ACT, device="cpu", n_envs=n_envs, reward_dim=reward_dim, **kwargs
    )


def add(buffer, t, infos, reward=None, n_envs=1):
    obs = np.full((n_envs, 3), t, np.float32)
    reward = np.full(n_envs, 0.5 * t, np.float32) if reward is None else reward
    buffer.add(obs, obs + 1, np.zeros((n_envs, 2), np.float32), reward, np.zeros(n_envs), infos)


def test_stores_and_samples_vector_rewards_and_costs_of_the_same_transition():
    buffer = make_buffer(reward_dim=2, n_envs=2)
    for t in range(20):
        infos = [{"vector_reward": np.array([t, 2 * t + e]), "cost": float((t + e) % 2)} for e in range(2)]
        obs = np.stack([np.full(3, 10 * e + t, np.float32) for e in range(2)]) / 10
        buffer.add(obs, obs, np.zeros((2, 2), np.float32), np.array([t, t], np.float32), np.zeros(2), infos)
    data = buffer.sample(256)
    assert isinstance(data, MultiObjectiveReplayBufferSamples)
    assert data.vector_rewards.shape == (256, 2) and data.costs.shape == (256, 1)
    assert data.observations.shape == (256, 3) and data.rewards.shape == (256, 1)
    # Every field of a sampled row comes from the same (time, env) transition
    t = data.rewards[:, 0]
    env = th.round(data.observations[:, 0] * 10 - t) / 10
    assert th.allclose(data.vector_rewards[:, 0], t)
    assert th.allclose(data.vector_rewards[:, 1], 2 * t + env)
    assert th.allclose(data.costs[:, 0], (t + env) % 2)
    assert set(env.tolist()) == {0.0, 1.0}


def test_scalar_reward_is_the_single_component_without_vector_reward():
    buffer = make_buffer(reward_dim=1)
    for t in range(10):
        add(buffer, t, [{"cost": 1.0}])
    data = buffer.sample(32)
    assert th.equal(data.vector_rewards, data.rewards)
    assert th.all(data.costs == 1.0)


def test_use_vector_reward_false_ignores_the_info_vector():
    buffer = make_buffer(reward_dim=1, use_vector_reward=False)
    for t in range(10):
        add(buffer, t, [{"cost": 0.0, "vector_reward": np.array([7.0, 8.0, 9.0])}])
    data = buffer.sample(16)
    assert th.equal(data.vector_rewards, data.rewards)


def test_missing_cost_warns_once_and_stores_zero():
    buffer = make_buffer(reward_dim=1)
    with pytest.warns(UserWarning, match="constraint is inactive") as record:
        for t in range(5):
            add(buffer, t, [{}])
    assert len([w for w in record if "inactive" in str(w.message)]) == 1
    assert np.all(buffer.costs[:5] == 0)


@pytest.mark.parametrize(
    "info, reward, match",
    [
        ({"vector_reward": [1.0, np.nan], "cost": 0.0}, 1.0, "vector_reward"),
        ({"vector_reward": [1.0, 2.0], "cost": np.inf}, 1.0, "cost"),
        ({"vector_reward": [1.0, 2.0], "cost": 0.0}, np.nan, "reward"),
        ({"vector_reward": [1, 2, 3], "cost": 0.0}, 1.0, "length 3.*3 entries.*reward_names"),
        ({"cost": 0.0}, 1.0, "no info\\['vector_reward'\\]"),
    ],
)
def test_bad_values_raise_naming_value_and_place(info, reward, match):
    buffer = make_buffer(reward_dim=2, n_envs=2)
    good = {"vector_reward": [0.0, 0.0], "cost": 0.0}
    with pytest.raises(ValueError, match=match) as error:
        add(buffer, 0, [good, info], reward=np.array([0.0, reward]), n_envs=2)
    assert "env index 1" in str(error.value)


def test_reward_dim_validated():
    with pytest.raises(ValueError, match="reward_dim"):
        make_buffer(reward_dim=0)
    with pytest.raises(ValueError, match="reward_dim must be 1"):
        make_buffer(reward_dim=2, use_vector_reward=False)


def test_optimize_memory_usage_next_obs():
    buffer = MultiObjectiveReplayBuffer(
        16, OBS, ACT, device="cpu", reward_dim=2, optimize_memory_usage=True, handle_timeout_termination=False
    )
    for t in range(10):
        add(buffer, t, [{"vector_reward": [t, t], "cost": 0.0}])
    data = buffer.sample(64)
    assert th.allclose(data.next_observations, data.observations + 1)
    assert th.allclose(data.vector_rewards[:, 0], data.observations[:, 0])


def test_non_finite_observation_is_refused_with_the_env_index():
    buffer = MultiObjectiveReplayBuffer(
        10, spaces.Box(-np.inf, np.inf, (3,)), spaces.Box(-1, 1, (1,)), n_envs=2, reward_dim=1
    )
    obs = np.zeros((2, 3), dtype=np.float32)
    bad = obs.copy()
    bad[1, 2] = np.nan
    infos = [{"cost": 0.0}, {"cost": 0.0}]
    args = (np.zeros((2, 1)), np.zeros(2), np.zeros(2), infos)
    with pytest.raises(ValueError, match=r"Non-finite next observation from env index 1: entries \[2\]"):
        buffer.add(obs, bad, *args)
    with pytest.raises(ValueError, match=r"Non-finite observation from env index 1"):
        buffer.add(bad, obs, *args)
    assert buffer.pos == 0  # nothing stored
    buffer.add(obs, obs, *args)
    assert buffer.pos == 1
