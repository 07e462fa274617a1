"""Critic output scales: each head's network fits its values divided by the running standard deviation
of that head's discounted returns (the RAMU reference implementation, Queeney & Benosman 2023, scales
its reward and cost critics this way).

Why: the critics' first layer ends in ``tanh`` (paper App. D.3), so their features are bounded and an
output of size ``1 / (1 - gamma)`` (100 for dm_control rewards at gamma 0.99) needs large final weights,
which Adam grows slowly; fitting values of order one instead is much faster. Unlike the reference, a
change of scale rescales the final layer so that the critic's outputs stay exactly what they were
(the "preserve outputs" half of PopArt, van Hasselt et al. 2016), instead of jumping.

The returns are computed per chunk of newly collected transitions, backwards, restarting at episode
ends and cut at the chunk's end (as the reference does).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.running_mean_std import RunningMeanStd


def discounted_returns(rewards: np.ndarray, episode_ends: np.ndarray, gamma: float) -> np.ndarray:
    """
    Discounted reward-to-go within a chunk of consecutive transitions.

    :param rewards: ``(T, n_envs, H)`` per-step rewards of H heads
    :param episode_ends: ``(T, n_envs)`` True where the transition ends an episode (termination or
        truncation): the return restarts there
    :param gamma: discount factor
    :return: ``(T, n_envs, H)`` with ``G_t = r_t + gamma * (1 - end_t) * G_{t+1}``, ``G_T = 0``
    """
    if rewards.ndim != 3 or episode_ends.shape != rewards.shape[:2]:
        raise ValueError(
            f"rewards must be (T, n_envs, H) and episode_ends (T, n_envs), got {rewards.shape} and "
            f"{episode_ends.shape}"
        )
    returns = np.zeros_like(rewards, dtype=np.float64)
    running = np.zeros(rewards.shape[1:], dtype=np.float64)
    keep = (1.0 - episode_ends.astype(np.float64))[..., None]
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = rewards[t] + gamma * keep[t] * running
        returns[t] = running
    return returns


class ValueScale:
    """
    Running standard deviation of each head's discounted returns, floored.

    :param n_heads: number of heads H
    :param floor: smallest scale (a head whose returns do not vary, e.g. a cost that never occurs)
    """

    def __init__(self, n_heads: int, floor: float = 1e-2):
        if floor <= 0:
            raise ValueError(f"floor must be > 0, got {floor!r}")
        self.rms = RunningMeanStd(shape=(n_heads,))
        self.floor = floor

    def update(self, returns: np.ndarray) -> None:
        """Add ``(N, H)`` returns to the running statistics."""
        if returns.size:
            self.rms.update(returns.reshape(-1, self.rms.mean.shape[0]))

    @property
    def scale(self) -> np.ndarray:
        """``(H,)`` scales: 1 before any data, else ``max(std, floor)``."""
        if self.rms.count <= 1:  # RunningMeanStd starts with a pseudo-count of 1e-4
            return np.ones_like(self.rms.var)
        return np.maximum(np.sqrt(self.rms.var), self.floor)
