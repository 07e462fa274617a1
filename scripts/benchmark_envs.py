"""Env steps per second of each RWRL id next to the bare dm_control task, in the same run.

For each id: the bare ``dm_control.suite.load(domain, task)`` environment and the registered
``gymnasium.make(id)`` stack (RWRLEnv + vector-reward + perturbation wrappers + Gymnasium's
own wrappers) take the same uniform random actions for ``--steps`` steps, resetting at episode
ends (both count the resets). The best of ``--repeats`` alternating rounds is kept for each,
which damps noise from other processes. Target: ratio (registered / bare) >= 0.85.

    python scripts/benchmark_envs.py --steps 2000
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from dm_control import suite  # noqa: E402

import sb3_mpac  # noqa: E402,F401  (registers the ids)
from sb3_mpac.envs import RWRL_IDS  # noqa: E402
from sb3_mpac.envs.rwrl import TASKS  # noqa: E402


def bare_sps(domain: str, task: str, actions: np.ndarray) -> float:
    env = suite.load(domain, task, task_kwargs={"random": 0})
    env.reset()
    start = time.perf_counter()
    for action in actions:
        if env.step(action).last():
            env.reset()
    return len(actions) / (time.perf_counter() - start)


def registered_sps(env_id: str, actions: np.ndarray, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="env steps per measurement")
    parser.add_argument("--repeats", type=int, default=2, help="alternating rounds; the best is kept")
    parser.add_argument("--ids", nargs="*", default=list(RWRL_IDS), help="env ids to measure")
    args = parser.parse_args()

    rows = []
    print(f"{'env id':<22}{'bare dm_control':>17}{'registered':>12}{'ratio':>8}")
    for env_id in args.ids:
        t = TASKS[env_id]
        space = gym.make(env_id).action_space
        actions = np.random.default_rng(0).uniform(space.low, space.high, (args.steps, *space.shape))
        bare, ours = 0.0, 0.0
        for _ in range(args.repeats):
            bare = max(bare, bare_sps(t.domain, t.task, actions))
            ours = max(ours, registered_sps(env_id, actions))
        rows.append(
            {
                "env_id": env_id,
                "bare_sps": round(bare, 1),
                "registered_sps": round(ours, 1),
                "ratio": round(ours / bare, 3),
            }
        )
        print(f"{env_id:<22}{bare:>17.0f}{ours:>12.0f}{ours / bare:>8.3f}")
    print(json.dumps({"benchmark": "envs", "steps": args.steps, "repeats": args.repeats, "rows": rows}))


if __name__ == "__main__":
    main()
