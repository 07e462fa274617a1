"""A short learning test: MPO holds a point mass at the origin within 500 updates.

``PointMass-v0`` (v' = 0.9 v + 0.1 a, x' = x + v', reward -x^2, gamma 0.9) needs a critic that resolves
how the action changes the future. With the defaults (critic output scales, strong initial KL duals,
the E-step on the freshly updated critics) MPO regulates after 2000 env steps (500 updates); with the
earlier configuration it drifted away (returns of several hundred below zero; holding still scores
about -33).
"""

import gymnasium as gym
import numpy as np
import torch as th

import sb3_mpac  # noqa: F401  (registers PointMass-v0)
from sb3_mpac import MPO

SETTINGS = dict(
    learning_starts=1000,
    train_freq=100,
    gradient_steps=50,
    gamma=0.9,
    batch_size=256,
    policy_kwargs=dict(net_arch=[64, 64]),
    seed=0,
)
#: The configuration before the learning fixes (every other argument as today)
EARLIER = dict(
    normalize_values=False,
    init_dual_kl_mean=1.0,
    init_dual_kl_std=10.0,
    e_step_critic="target",
    clip_critic_actions=False,
    shared_target_noise=False,
)


def mean_return(model: MPO, episodes: int = 5) -> float:
    env, returns = gym.make("PointMass-v0"), []
    for episode in range(episodes):
        obs, _ = env.reset(seed=10_000 + episode)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def test_mpo_learns_to_hold_a_point_mass_and_the_earlier_configuration_did_not():
    th.set_num_threads(1)
    fixed = MPO("MlpPolicy", gym.make("PointMass-v0"), **SETTINGS)
    fixed.learn(2000)
    earlier = MPO("MlpPolicy", gym.make("PointMass-v0"), **SETTINGS, **EARLIER)
    earlier.learn(2000)
    assert fixed._n_updates == earlier._n_updates == 500
    good, bad = mean_return(fixed), mean_return(earlier)
    assert good > -100, f"MPO did not learn to regulate: mean return {good:.1f}"
    assert bad < -200, f"the earlier configuration learned too ({bad:.1f}): this test no longer separates"
