"""Learning check (not a test): MPAC and MPO with small networks on a cheap task, curves side by side.

Trains each method for ``--steps`` env steps, evaluating the deterministic policy every
``--eval-freq`` steps (``--eval-episodes`` episodes: mean return and mean episode cost), then
prints both curves in one table. The default task is the SafePointMass toy env (100-step
episodes): a random policy scores about 50, driving straight to the goal about 90 (crossing the hazard).

    python scripts/learning_check.py                       # toy env, ~8 min on one core
    python scripts/learning_check.py --env CartpoleSwingup-RWRL --steps 30000
"""

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th

from sb3_mpac import MPAC, MPO
from sb3_mpac.envs.toy import SafePointMassEnv


def make_env(env_id: str) -> gym.Env:
    return SafePointMassEnv() if env_id == "toy" else gym.make(env_id)


def evaluate(model: MPAC, env: gym.Env, n_episodes: int, seed: int) -> tuple[float, float]:
    """Mean return and mean episode cost of the deterministic policy."""
    returns, costs = [], []
    for episode in range(n_episodes):
        obs, _ = env.reset(seed=seed + episode)
        done, total, cost = False, 0.0, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            cost += float(info.get("cost", 0.0))
            done = terminated or truncated
        returns.append(total)
        costs.append(cost)
    return float(np.mean(returns)), float(np.mean(costs))


def run(cls: type[MPAC], args: argparse.Namespace) -> list[tuple[int, float, float]]:
    model = cls(
        "MlpPolicy",
        make_env(args.env),
        learning_starts=args.learning_starts,
        train_freq=200,
        gradient_steps=int(200 * args.updates_per_step),
        batch_size=args.batch_size,
        n_action_samples=10,
        cost_limit=args.cost_limit,
        cost_horizon=args.horizon,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=args.seed,
    )
    eval_env = make_env(args.env)
    curve = [(0, *evaluate(model, eval_env, args.eval_episodes, 10_000))]
    start = time.time()
    while model.num_timesteps < args.steps:
        model.learn(args.eval_freq, reset_num_timesteps=False)
        mean_return, mean_cost = evaluate(model, eval_env, args.eval_episodes, 10_000)
        curve.append((model.num_timesteps, mean_return, mean_cost))
        print(
            f"{cls.__name__:5s} step {model.num_timesteps:6d}  return {mean_return:8.2f}"
            f"  cost {mean_cost:7.2f}"
            f"  ({time.time() - start:5.0f} s)",
            flush=True,
        )
    return curve


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="toy", help="'toy' (SafePointMass) or a gymnasium id")
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--eval-freq", type=int, default=3_000)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--updates-per-step", type=float, default=0.5)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--cost-limit", type=float, default=10.0, help="per-episode budget")
    parser.add_argument("--horizon", type=int, default=100, help="episode length for the budget")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    curves = {cls.__name__: run(cls, args) for cls in (MPAC, MPO)}
    print(f"\n{args.env}: deterministic evaluation, {args.eval_episodes} episodes per point")
    print(f"{'step':>7} | {'MPAC return':>11} {'MPAC cost':>9} | {'MPO return':>10} {'MPO cost':>8}")
    for (step, r_a, c_a), (_, r_b, c_b) in zip(curves["MPAC"], curves["MPO"], strict=True):
        print(f"{step:7d} | {r_a:11.2f} {c_a:9.2f} | {r_b:10.2f} {c_b:8.2f}")


if __name__ == "__main__":
    main()
