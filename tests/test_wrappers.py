"""Wrappers on their own around dm_control tasks, and the generic cost / vector-reward adapters."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from dm_control import suite
from gymnasium import spaces

from sb3_mpac.envs import (
    CostInfoWrapper,
    EpisodeCostWrapper,
    PerturbationWrapper,
    VectorRewardInfoWrapper,
    VectorRewardWrapper,
    episode_info_keywords,
)
from sb3_mpac.envs.rwrl import RWRLEnv


def random_actions(env, n, seed=0):
    return np.random.default_rng(seed).uniform(
        env.action_space.low, env.action_space.high, (n, *env.action_space.shape)
    )


def test_vector_reward_wrapper_around_bare_dm_control_cartpole():
    env = VectorRewardWrapper(suite.load("cartpole", "swingup", task_kwargs={"random": 0}))
    assert env.get_wrapper_attr("reward_names") == ["upright_control", "smooth_centered", "task"]
    env.reset(seed=0)
    for a in random_actions(env, 30):
        _, reward, _, _, info = env.step(a)
        vec = info["vector_reward"]
        assert vec.dtype == np.float32 and vec[2] == pytest.approx(reward, rel=1e-6)
        assert reward == pytest.approx(float(vec[0]) * float(vec[1]), rel=1e-5)


def test_vector_reward_wrapper_around_shimmy_walker_run():
    from shimmy import DmControlCompatibilityV0

    env = VectorRewardWrapper(
        DmControlCompatibilityV0(suite.load("walker", "run", task_kwargs={"random": 1}))
    )
    assert (env.domain, env.task_name) == ("walker", "run")
    env.reset()
    for a in random_actions(env, 20):
        _, reward, _, _, info = env.step(a)
        assert info["vector_reward"][0] == pytest.approx(reward, rel=1e-6, abs=1e-8)


def test_vector_reward_wrapper_quadruped_margin_option():
    dm = suite.load("quadruped", "walk", task_kwargs={"random": 2})
    env = VectorRewardWrapper(dm, upright_margin=2.0)
    env.reset()
    for a in random_actions(env, 10):
        _, reward, _, _, info = env.step(a)
        assert info["vector_reward"][2] == pytest.approx(reward, rel=1e-6, abs=1e-8)
    with pytest.raises(ValueError, match="upright_margin applies only to quadruped"):
        VectorRewardWrapper(suite.load("cartpole", "swingup"), upright_margin=2.0)


def test_perturbation_wrapper_around_bare_dm_control():
    dm = suite.load("cartpole", "swingup", task_kwargs={"random": 0})
    env = PerturbationWrapper(dm, {"param": "pole_length", "value": 2.0})
    _, info = env.reset()
    assert info["perturbation"] == {"pole_length": 2.0}
    assert dm.physics.named.model.geom_size["pole_1", 1] == pytest.approx(1.0)
    assert dm.physics.named.model.body_mass["pole_1"] == pytest.approx(0.2)
    _, _, _, _, info = env.step(np.zeros(1))
    assert info["perturbation"] == {"pole_length": 2.0}


def test_wrappers_compose_both_ways_around_rwrl_env():
    inner = RWRLEnv("walker", "walk")
    env = VectorRewardWrapper(PerturbationWrapper(inner, {"param": "thigh_length", "value": 0.3}))
    _, info = env.reset(seed=0)
    assert info["perturbation"] == {"thigh_length": 0.3}
    assert inner.physics.named.model.geom_size["left_thigh", 1] == pytest.approx(0.3)
    for a in random_actions(env, 10):
        _, reward, _, _, info = env.step(a)
        # the probes were rebound to the rebuilt model: reward and components read the same physics
        assert reward == pytest.approx(inner.dm_task.get_reward(inner.physics), rel=1e-12)
        assert info["vector_reward"][0] == pytest.approx(reward, rel=1e-6)


def test_wrappers_need_a_known_dm_control_task():
    with pytest.raises(ValueError, match="domain= and task="):
        VectorRewardWrapper(suite.load("cartpole", "balance"))
    with pytest.raises(ValueError, match="'hop'"):
        PerturbationWrapper(suite.load("walker", "walk"), domain="walker", task="hop")
    with pytest.raises(TypeError, match="dm_control physics"):
        VectorRewardWrapper(gym.make("Pendulum-v1"), domain="cartpole", task="swingup")
    with pytest.raises(TypeError, match="gymnasium.Env or a dm_control"):
        PerturbationWrapper("cartpole")


class SafetyEnv(gym.Env):
    """A safety-gymnasium style env: step returns (obs, reward, cost, terminated, truncated, info)."""

    observation_space = spaces.Box(-10.0, 10.0, (1,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = np.zeros(1, dtype=np.float32)
        return self.x.copy(), {}

    def step(self, action):
        self.x = self.x + np.asarray(action, dtype=np.float32)
        cost = float(abs(self.x[0]) > 2.5)
        return self.x.copy(), -abs(float(self.x[0])), cost, False, False, {"x": float(self.x[0])}


class PlainEnv(SafetyEnv):
    def step(self, action):
        obs, reward, _, terminated, truncated, info = super().step(action)
        return obs, reward, terminated, truncated, info


class MOEnv(SafetyEnv):
    """An MO-Gymnasium style env: vector reward and a reward_space."""

    reward_space = spaces.Box(-np.inf, np.inf, (2,), np.float32)

    def step(self, action):
        obs, _, _, terminated, truncated, info = super().step(action)
        return obs, np.array([obs[0], -2.0 * obs[0]], dtype=np.float32), terminated, truncated, info


def test_cost_adapter_from_six_tuple():
    env = CostInfoWrapper(SafetyEnv())
    env.reset(seed=0)
    costs = [env.step(np.ones(1, dtype=np.float32))[4]["cost"] for _ in range(3)]
    assert costs == [0.0, 0.0, 1.0]
    out = env.step(np.ones(1, dtype=np.float32))
    assert len(out) == 5 and out[4]["x"] == 4.0


def test_cost_adapter_from_callable():
    seen = []

    def cost_fn(obs, action, info):
        seen.append(float(action[0]))
        return obs[0] < -0.5

    env = CostInfoWrapper(PlainEnv(), cost_fn=cost_fn)
    env.reset(seed=0)
    infos = [env.step(-np.ones(1, dtype=np.float32) * 0.4)[4] for _ in range(2)]
    assert [i["cost"] for i in infos] == [0.0, 1.0] and seen == pytest.approx([-0.4, -0.4])
    assert isinstance(infos[0]["cost"], float)


def test_cost_adapter_bad_input():
    with pytest.raises(TypeError, match="callable"):
        CostInfoWrapper(PlainEnv(), cost_fn=3.0)
    env = CostInfoWrapper(PlainEnv())
    env.reset()
    with pytest.raises(ValueError, match="5-tuple.*cost, terminated"):
        env.step(np.zeros(1, dtype=np.float32))
    env = CostInfoWrapper(SafetyEnv(), cost_fn=lambda obs, action, info: 0.0)
    env.reset()
    with pytest.raises(ValueError, match="6-tuple"):
        env.step(np.zeros(1, dtype=np.float32))


def test_vector_reward_adapter_default_sum_and_weights():
    env = VectorRewardInfoWrapper(MOEnv())
    assert env.get_wrapper_attr("reward_names") == ["reward_0", "reward_1"]
    assert env.get_wrapper_attr("reward_risks") == ["expectation", "expectation"]
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.ones(1, dtype=np.float32))
    np.testing.assert_array_equal(info["vector_reward"], np.array([1.0, -2.0], dtype=np.float32))
    assert info["vector_reward"].dtype == np.float32
    assert isinstance(reward, float) and reward == pytest.approx(-1.0)  # default: sum
    env = VectorRewardInfoWrapper(
        MOEnv(), weights=[0.5, 0.25], reward_names=["a", "b"], reward_risks=["cvar_0.5", "expectation"]
    )
    env.reset(seed=0)
    _, reward, _, _, _ = env.step(np.ones(1, dtype=np.float32))
    assert reward == pytest.approx(0.5 * 1.0 + 0.25 * -2.0)
    assert env.get_wrapper_attr("reward_risks") == ["cvar_0.5", "expectation"]


def test_vector_reward_adapter_bad_input():
    with pytest.raises(ValueError, match="reward_space"):
        VectorRewardInfoWrapper(PlainEnv())
    with pytest.raises(ValueError, match="reward_names has 3 entries, the reward has 2"):
        VectorRewardInfoWrapper(MOEnv(), reward_names=["a", "b", "c"], weights=[1.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        VectorRewardInfoWrapper(MOEnv(), weights=[1.0, np.nan])
    env = VectorRewardInfoWrapper(MOEnv(), weights=[1.0, 1.0, 1.0])
    env.reset()
    with pytest.raises(ValueError, match=r"shape \(2,\).*\(3,\)"):
        env.step(np.zeros(1, dtype=np.float32))


def monitor_rows(path):
    import pandas as pd

    return pd.read_csv(path, skiprows=1)  # line 1 is Monitor's JSON header


def test_episode_cost_wrapper_sums_cost_and_violations_and_monitor_writes_them(tmp_path):
    from stable_baselines3.common.monitor import Monitor

    # gym.make adds the wrapper; an outer TimeLimit ends the episodes: the totals are still there
    env = gym.make("SafePointMass-v0", max_episode_steps=40)
    keys = episode_info_keywords(env)
    assert keys == ("episode_cost", "episode_violations_hazard_and_speed")
    assert episode_info_keywords("SafePointMass-v0") == keys
    env = Monitor(env, str(tmp_path / "run"), info_keywords=keys)
    expected = []
    for episode in range(2):
        env.reset(seed=episode)
        cost = violations = 0
        done = False
        while not done:  # full push toward the goal: through the hazard and over the speed limit
            _, _, terminated, truncated, info = env.step(np.ones(2, dtype=np.float32))
            cost += info["cost"]
            violations += int(not info["constraints"][0])
            assert info["episode_cost"] == cost and info["episode_violations_hazard_and_speed"] == violations
            done = terminated or truncated
        expected.append(cost)
    env.close()
    rows = monitor_rows(tmp_path / "run.monitor.csv")
    assert list(rows.columns) == ["r", "l", "t", *keys]
    assert rows["l"].tolist() == [40, 40]
    assert rows["episode_cost"].tolist() == expected and min(expected) > 0  # reset started the sum again
    assert rows["episode_violations_hazard_and_speed"].tolist() == expected


def test_episode_cost_wrapper_counts_each_rwrl_constraint(tmp_path):
    from stable_baselines3.common.monitor import Monitor

    env = gym.make("CartpoleSwingup-RWRL", safety_coeff=0.05, max_episode_steps=60)
    keys = episode_info_keywords("CartpoleSwingup-RWRL")
    assert (
        keys
        == episode_info_keywords(env)
        == (
            "episode_cost",
            "episode_violations_slider_pos",
            "episode_violations_slider_accel",
            "episode_violations_balance_velocity",
        )
    )
    env = Monitor(env, str(tmp_path / "cartpole"), info_keywords=keys)
    env.reset(seed=0)
    flags = []
    for a in random_actions(env, 60, seed=3):
        _, _, _, truncated, info = env.step(np.abs(a))  # pushes the cart right, past the slider limit
        flags.append(info["constraints"])
    assert truncated
    row = monitor_rows(tmp_path / "cartpole.monitor.csv").iloc[0]
    violated = (~np.array(flags)).sum(axis=0)
    assert [row[k] for k in keys[1:]] == violated.tolist() and violated[0] > 0
    assert row["episode_cost"] == violated[0]  # the cost counts slider_pos (Table 3)


def test_episode_cost_wrapper_bad_input():
    assert episode_info_keywords("PointMass-v0") == () and episode_info_keywords("Pendulum-v1") == ()
    assert episode_info_keywords(gym.make("PointMass-v0")) == ()
    env = EpisodeCostWrapper(PlainEnv())
    assert env.info_keywords == ("episode_cost",)  # no constraint_names: only the cost
    env.reset()
    with pytest.raises(ValueError, match=r"needs info\['cost'\].*\['x'\].*CostInfoWrapper"):
        env.step(np.zeros(1, dtype=np.float32))
    env = EpisodeCostWrapper(CostInfoWrapper(SafetyEnv()), constraint_names=["a", "b"])
    env.reset()
    with pytest.raises(ValueError, match=r"0 flags, expected one per constraint of \['a', 'b'\]"):
        env.step(np.ones(1, dtype=np.float32))
    with pytest.raises(TypeError, match="sequence of names, got 'ab'"):
        EpisodeCostWrapper(PlainEnv(), constraint_names="ab")
