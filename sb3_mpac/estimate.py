"""Compute estimate of a protocol's jobs (``scripts/reproduce.py --dry-run``).

:func:`count_updates` counts the gradient updates of an SB3 off-policy run, :func:`measure_speed`
times the real update of a job's configuration, and :func:`estimate_compute` turns both into hours
per job and core-hours per (method, task). :func:`estimate_from_durations` estimates the jobs still to
run from what the finished ones recorded instead.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sb3_mpac.protocol import ProtocolJob


def count_updates(n_timesteps: int, learning_starts: int, train_freq: Any, gradient_steps: int) -> int:
    """
    Gradient updates of an SB3 off-policy run with one env: ``ceil(n / train_freq)`` rollouts of
    ``train_freq`` steps, each followed (once past ``learning_starts`` steps) by ``gradient_steps``
    updates (-1: as many as the rollout's steps).

    :param n_timesteps: training steps
    :param learning_starts: steps before the first update
    :param train_freq: steps per rollout (an int, or ``(n, "step")``)
    :param gradient_steps: updates per rollout, or -1
    :return: the number of updates
    """
    if isinstance(train_freq, list | tuple):
        if len(train_freq) != 2 or train_freq[1] != "step":
            raise ValueError(f"cannot count updates for train_freq={train_freq!r} (only steps, not episodes)")
        train_freq = train_freq[0]
    train_freq = int(train_freq)
    per_rollout = train_freq if int(gradient_steps) < 0 else int(gradient_steps)
    rollouts = math.ceil(n_timesteps / train_freq)
    return sum(per_rollout for k in range(1, rollouts + 1) if k * train_freq > learning_starts)


def job_updates(job: ProtocolJob) -> int:
    """Gradient updates of a job's training (from its Zoo hyperparameters)."""
    params = job.zoo_hyperparams()
    return count_updates(
        job.n_timesteps,
        int(params.get("learning_starts", 100)),
        params.get("train_freq", 1),
        params.get("gradient_steps", 1),
    )


def job_env_steps(job: ProtocolJob) -> int:
    """Environment steps of a job: training, the Zoo's periodic evaluations, the perturbed grid(s)."""
    import gymnasium as gym

    episode = job.evaluation["max_episode_steps"] or gym.spec(job.env_id).max_episode_steps or 1000
    full = gym.spec(job.env_id).max_episode_steps or 1000
    t = job.training
    periodic = (job.n_timesteps // t["eval_freq"]) * t["eval_episodes"] * full if t["eval_freq"] > 0 else 0
    grids = 2 if job.evaluation.get("best_feasible") else 1  # the final model's, the selected one's
    return job.n_timesteps + periodic + grids * job.n_episodes() * episode


@dataclass
class Speed:
    """Measured (or given) speed of one method on one task."""

    updates_per_second: float
    steps_per_second: float | None = None
    measured: bool = False


def measure_speed(job: ProtocolJob, seconds: float = 1.0, device: str = "cpu", min_updates: int = 3) -> Speed:
    """
    Time the real update of a job's configuration: the model the Zoo would build (its
    ``zoo_hyperparams`` entry with the protocol's hyperparameters), a replay buffer filled by the
    policy acting in the env (which times the env steps, inference included), then single
    ``model.train(1)`` calls for about ``seconds`` (at least ``min_updates``; median time).

    :param job: any job of the (method, task)
    :param seconds: timing budget of the updates
    :param device: torch device
    :param min_updates: fewest timed updates
    :return: updates/s and env steps/s
    """
    import gymnasium as gym
    import numpy as np
    import torch as th
    from stable_baselines3.common.logger import configure

    from sb3_mpac.zoo import algo_class

    params = job.zoo_hyperparams()
    env_kwargs = params.pop("env_kwargs", None) or {}
    policy = params.pop("policy", "MlpPolicy")
    for key in ("n_timesteps", "normalize", "n_envs", "monitor_kwargs", "env_wrapper", "frame_stack"):
        params.pop(key, None)
    if isinstance(params.get("policy_kwargs"), str):  # as the Zoo does with its YAML strings
        params["policy_kwargs"] = eval(params["policy_kwargs"], {"dict": dict, "th": th, "nn": th.nn})
    batch = int(params.get("batch_size", 256))
    params.update(buffer_size=max(10 * batch, 2000), learning_starts=0)
    model = algo_class(job.algo)(policy, gym.make(job.env_id, **env_kwargs), seed=0, device=device, **params)
    model.set_logger(configure(None, []))
    venv, buffer = model.env, model.replay_buffer
    obs = venv.reset()
    n_fill = max(2 * batch, 500)
    start = time.perf_counter()
    for _ in range(n_fill):
        action, _ = model.predict(obs, deterministic=False)
        new_obs, rewards, dones, infos = venv.step(action)
        next_obs = new_obs.copy()
        for i, done in enumerate(dones):
            if done and infos[i].get("terminal_observation") is not None:
                next_obs[i] = infos[i]["terminal_observation"]
        buffer.add(obs, next_obs, model.policy.scale_action(np.asarray(action)), rewards, dones, infos)
        obs = new_obs
    steps_per_second = n_fill / (time.perf_counter() - start)

    def sync() -> None:
        if model.device.type == "cuda":
            th.cuda.synchronize(model.device)

    model.train(1, batch)  # warm-up
    sync()
    times: list[float] = []
    budget = time.perf_counter()
    while len(times) < min_updates or time.perf_counter() - budget < seconds:
        start = time.perf_counter()
        model.train(1, batch)
        sync()
        times.append(time.perf_counter() - start)
    venv.close()
    return Speed(1.0 / statistics.median(times), steps_per_second, measured=True)


@dataclass
class Estimate:
    """Compute of a set of jobs: per (label, task) rows and totals, in seconds of one job slot."""

    rows: list[dict[str, Any]]
    total_seconds: float
    longest_job_seconds: float
    env_steps_counted: bool

    def wall_seconds(self, n_parallel: int) -> float:
        """A lower bound of the wall time with ``n_parallel`` jobs at a time."""
        return max(self.total_seconds / max(1, n_parallel), self.longest_job_seconds)


def _groups(jobs: Sequence[ProtocolJob]) -> dict[tuple[str, str], list[ProtocolJob]]:
    """The jobs per (label, task), in the order they come."""
    groups: dict[tuple[str, str], list[ProtocolJob]] = {}
    for job in jobs:
        groups.setdefault((job.label, job.env_id), []).append(job)
    return groups


def _estimate(rows: list[dict[str, Any]], env_steps_counted: bool) -> Estimate:
    """The totals of rows with ``jobs`` and ``hours_per_job``."""
    seconds = [(row["hours_per_job"] * 3600, row["jobs"]) for row in rows]
    total = sum(per_job * n for per_job, n in seconds)
    return Estimate(rows, total, max((per_job for per_job, _ in seconds), default=0.0), env_steps_counted)


def estimate_compute(jobs: Sequence[ProtocolJob], speeds: dict[tuple[str, str], Speed]) -> Estimate:
    """
    Seconds per job = updates / updates-per-second (+ env steps / steps-per-second when known).

    :param jobs: the jobs to count
    :param speeds: ``(label, task) -> Speed``
    :return: the estimate
    """
    rows, with_env = [], True
    for (label, task), group in _groups(jobs).items():
        speed = speeds[(label, task)]
        updates = job_updates(group[0])
        steps = job_env_steps(group[0])
        seconds = updates / speed.updates_per_second
        if speed.steps_per_second:
            seconds += steps / speed.steps_per_second
        else:
            with_env = False
        rows.append(
            {
                "label": label,
                "task": task,
                "jobs": len(group),
                "updates_per_job": updates,
                "env_steps_per_job": steps,
                "updates_per_second": speed.updates_per_second,
                "steps_per_second": speed.steps_per_second,
                "measured": speed.measured,
                "hours_per_job": seconds / 3600,
                "core_hours": seconds * len(group) / 3600,
            }
        )
    return _estimate(rows, with_env)


def estimate_from_durations(
    jobs: Sequence[ProtocolJob], durations: dict[tuple[str, str], list[float]], timed: Estimate
) -> Estimate:
    """
    The compute of ``jobs`` at the durations finished jobs recorded: seconds per job = the median of the
    recorded seconds (training + evaluation) of the finished jobs of the same method and task. Those
    were measured on the machine that ran them, with whatever else it ran at the time, so they count what
    a timed estimate leaves out (the training-time evaluations, two jobs sharing a memory bus). Where no
    job of a method and task has finished, ``timed``'s seconds per job are used.

    :param jobs: the jobs to count (those still to run)
    :param durations: ``(label, task) -> recorded seconds`` of the finished jobs
    :param timed: :func:`estimate_compute` of the same jobs
    :return: rows with ``label, task, jobs, finished, hours_per_job, core_hours, basis``
        (``"recorded"``, or ``"speed"`` where ``timed`` gave the seconds)
    """
    timed_hours = {(row["label"], row["task"]): row["hours_per_job"] for row in timed.rows}
    rows = []
    for (label, task), group in _groups(jobs).items():
        recorded = durations.get((label, task), [])
        hours = statistics.median(recorded) / 3600 if recorded else timed_hours[(label, task)]
        rows.append(
            {
                "label": label,
                "task": task,
                "jobs": len(group),
                "finished": len(recorded),
                "hours_per_job": hours,
                "core_hours": hours * len(group),
                "basis": "recorded" if recorded else "speed",
            }
        )
    return _estimate(rows, timed.env_steps_counted)
