"""Replay buffer that also stores each transition's vector reward and cost.

The vector reward (``info["vector_reward"]``, the paper's reward components, Eq. 6-7) and the
cost (``info["cost"]``, Eq. 8) are read from the ``infos`` that SB3 passes to ``add``. Sampling
gathers every field with one flat index array and moves the batch to the device in one copy.
"""

import warnings
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize


class IncompatibleBufferError(ValueError):
    """A saved replay buffer that does not fit the model it is loaded into (``n_envs``, shapes)."""


class MultiObjectiveReplayBufferSamples(NamedTuple):
    """A sampled batch: SB3's ``ReplayBufferSamples`` plus vector rewards ``(B, m)`` and costs ``(B, 1)``."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    vector_rewards: th.Tensor
    costs: th.Tensor


def _check_finite(value: np.ndarray, what: str, env_index: int) -> None:
    if not np.all(np.isfinite(value)):
        raise ValueError(
            f"Non-finite {what} {value.tolist()!r} from env index {env_index}: rewards and costs "
            "must be finite real numbers (no NaN or inf)."
        )


def _check_finite_observation(value: Any, what: str, n_envs: int) -> None:
    """A float observation batch ``(n_envs, ...)`` must be finite."""
    array = np.asarray(value)
    if not np.issubdtype(array.dtype, np.floating):
        return
    rows = array.reshape(n_envs, -1)
    finite = np.isfinite(rows)
    if not finite.all():
        env_index = int(np.argmin(finite.all(axis=1)))
        bad = np.flatnonzero(~finite[env_index])
        raise ValueError(
            f"Non-finite {what} from env index {env_index}: entries {bad[:10].tolist()} of its "
            f"{rows.shape[1]} are {rows[env_index, bad[:10]].tolist()!r}. Observations must be finite real "
            "numbers (no NaN or inf) before they are stored and trained on; check the env or the wrapper "
            "that computes them."
        )


class MultiObjectiveReplayBuffer(ReplayBuffer):
    """
    Replay buffer for constrained multi-objective transitions (s, a, r, r_vec, c, s').

    When the env gives no ``info["vector_reward"]`` (or ``use_vector_reward=False``), the scalar
    reward is the single component (``reward_dim`` must then be 1). When it gives no
    ``info["cost"]``, the cost is 0 and (with ``warn_missing``) a warning says once that the
    constraint is inactive. ``missing_cost`` and ``missing_vector_reward`` record whether that happened
    (MPAC warns itself, once and only where it matters, e.g. not for unconstrained MPO).
    Vector rewards are stored as given (``VecNormalize`` normalizes only the scalar reward).

    :param buffer_size: Max number of transitions in the buffer
    :param observation_space: Observation space
    :param action_space: Action space
    :param device: PyTorch device
    :param n_envs: Number of parallel environments
    :param optimize_memory_usage: SB3's memory-efficient variant (next obs shared with obs)
    :param handle_timeout_termination: Treat time-limit truncations as non-terminal
    :param reward_dim: Number of reward components m (one per reward critic head)
    :param use_vector_reward: Read ``info["vector_reward"]``; if False the scalar reward is the
        single component even when the env provides a vector reward
    :param warn_missing: Warn once when the env gives no ``info["cost"]``
    """

    vector_rewards: np.ndarray
    costs: np.ndarray

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        reward_dim: int = 1,
        use_vector_reward: bool = True,
        warn_missing: bool = True,
    ):
        if not isinstance(reward_dim, int | np.integer) or reward_dim < 1:
            raise ValueError(f"reward_dim must be a positive integer, got {reward_dim!r}")
        if not use_vector_reward and reward_dim != 1:
            raise ValueError(
                "use_vector_reward=False makes the scalar reward the single component, so reward_dim "
                f"must be 1, got {reward_dim}"
            )
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )
        self.reward_dim = int(reward_dim)
        self.use_vector_reward = use_vector_reward
        self.vector_rewards = np.zeros((self.buffer_size, self.n_envs, self.reward_dim), dtype=np.float32)
        self.costs = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)
        self.warned_no_cost = False
        self.warn_missing = warn_missing
        self.missing_cost = False
        self.missing_vector_reward = False

    def _read_info(self, reward: np.ndarray, infos: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
        """Vector rewards ``(n_envs, m)`` and costs ``(n_envs,)`` from the infos, validated."""
        vector_rewards = np.empty((self.n_envs, self.reward_dim), dtype=np.float32)
        costs = np.empty(self.n_envs, dtype=np.float32)
        for env_index, info in enumerate(infos):
            vector_reward = info.get("vector_reward") if self.use_vector_reward else None
            if vector_reward is None:
                self.missing_vector_reward = self.missing_vector_reward or self.use_vector_reward
                if self.reward_dim != 1:
                    raise ValueError(
                        f"The buffer expects {self.reward_dim} reward components but env index {env_index} "
                        "gives no info['vector_reward']; configure one reward component (reward_risks of "
                        "length 1) or use an env that reports its vector reward."
                    )
                vector_reward = np.reshape(reward[env_index], (1,))
            else:
                vector_reward = np.asarray(vector_reward, dtype=np.float64).reshape(-1)
                if vector_reward.shape[0] != self.reward_dim:
                    raise ValueError(
                        f"info['vector_reward'] of env index {env_index} has length "
                        f"{vector_reward.shape[0]} but {self.reward_dim} risk measures (reward components) "
                        f"are configured; they must match: pass reward_risks with {vector_reward.shape[0]} "
                        "entries (one risk measure per component), or give the env a reward_names attribute "
                        f"with its {vector_reward.shape[0]} component names so that MPAC counts them."
                    )
                _check_finite(vector_reward, "info['vector_reward']", env_index)
            vector_rewards[env_index] = vector_reward

            cost = info.get("cost")
            if cost is None:
                self.missing_cost = True
                if self.warn_missing and not self.warned_no_cost:
                    warnings.warn(
                        "The env gives no info['cost']: the cost is taken as 0 and the safety constraint "
                        "is inactive.",
                        stacklevel=3,
                    )
                    self.warned_no_cost = True
                cost = 0.0
            cost = np.asarray(cost, dtype=np.float64)
            if cost.size != 1:
                raise ValueError(
                    f"info['cost'] of env index {env_index} must be a scalar, got {cost.tolist()!r}"
                )
            _check_finite(cost.reshape(1), "info['cost']", env_index)
            costs[env_index] = cost.item()
        return vector_rewards, costs

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        for what, value in (("observation", obs), ("next observation", next_obs)):
            _check_finite_observation(value, what, self.n_envs)
        reward = np.asarray(reward, dtype=np.float64).reshape(self.n_envs)
        for env_index in range(self.n_envs):
            _check_finite(reward[env_index : env_index + 1], "reward", env_index)
        vector_rewards, costs = self._read_info(reward, infos)
        # Written before super().add() advances self.pos
        self.vector_rewards[self.pos] = vector_rewards
        self.costs[self.pos] = costs
        super().add(obs, next_obs, action, reward, done, infos)

    def recent_observations(self, batch_size: int, window: int, env: VecNormalize | None = None) -> th.Tensor:
        """
        ``batch_size`` observations drawn uniformly from the last ``window`` transitions added (all
        envs together: ``ceil(window / n_envs)`` rows), normalized like :meth:`sample`'s: the states the
        policy visits now, where a constraint on it is estimated (``MPAC(constraint_states="recent")``).

        :param batch_size: number of observations
        :param window: how many of the newest transitions to draw from (>= 1)
        :param env: the VecNormalize wrapper whose statistics normalize the observations, if any
        :return: (batch_size, *obs_shape) tensor on the buffer's device
        """
        filled = self.buffer_size if self.full else self.pos
        if filled == 0:
            raise ValueError("recent_observations: the replay buffer is empty")
        rows_window = min(max(1, -(-window // self.n_envs)), filled)
        offsets = np.random.randint(1, rows_window + 1, size=batch_size)  # noqa: NPY002 (SB3 seeds np.random)
        rows = (self.pos - offsets) % self.buffer_size
        env_indices = np.random.randint(0, high=self.n_envs, size=batch_size)  # noqa: NPY002
        obs = self._normalize_obs(self.observations[rows, env_indices], env)
        return th.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> MultiObjectiveReplayBufferSamples:
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))  # noqa: NPY002 (SB3 seeds np.random)
        # One flat index into the (buffer_size * n_envs) rows of every array
        flat = batch_inds * self.n_envs + env_indices
        n_rows = self.buffer_size * self.n_envs

        def rows(array: np.ndarray, index: np.ndarray = flat) -> np.ndarray:
            return array.reshape(n_rows, *array.shape[2:])[index]

        obs = rows(self.observations)
        if self.optimize_memory_usage:
            next_index = ((batch_inds + 1) % self.buffer_size) * self.n_envs + env_indices
            next_obs = rows(self.observations, next_index)
        else:
            next_obs = rows(self.next_observations)
        batch = len(batch_inds)
        fields = (
            self._normalize_obs(obs, env).reshape(batch, -1),
            rows(self.actions).reshape(batch, -1),
            self._normalize_obs(next_obs, env).reshape(batch, -1),
            # Only dones that are not due to timeouts
            (rows(self.dones) * (1 - rows(self.timeouts))).reshape(-1, 1),
            self._normalize_reward(rows(self.rewards).reshape(-1, 1), env),
            rows(self.vector_rewards),
            rows(self.costs).reshape(-1, 1),
        )
        # One host-to-device copy for the whole batch, then views
        widths = [field.shape[1] for field in fields]
        packed = th.from_numpy(np.concatenate(fields, axis=1, dtype=np.float32)).to(self.device)
        obs_t, act_t, next_obs_t, *rest = th.split(packed, widths, dim=1)
        obs_shape = (batch, *self.obs_shape)
        return MultiObjectiveReplayBufferSamples(
            obs_t.reshape(obs_shape), act_t, next_obs_t.reshape(obs_shape), *rest
        )
