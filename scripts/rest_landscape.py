"""The true value of each reward component around "doing nothing", from the env alone (no learning).

Example::

    python scripts/rest_landscape.py --env CartpoleSwingup-RWRL --sigmas 0 0.1 0.3 0.5 1.0
    python scripts/rest_landscape.py --model mpo:logs/mpo/CartpoleSwingup-RWRL_1/CartpoleSwingup-RWRL.zip

For each noise level sigma the policy ``a ~ N(0, sigma^2)`` (clipped to the action box) runs from the
env's start states; printed per sigma: each reward component's discounted return (the value its critic
would learn for that policy at the start state), the equally weighted composite of Eq. 11 (what MPAC's
policy step maximizes while its weights are near uniform), and the episode cost. sigma = 0 is the rest.
On the cartpole swing-up the composite *falls* as the noise grows while the task reward rises: the
``smooth_centered`` component, which pays most for standing still, loses more from any motion than
the upright components gain, so around the rest the composite prefers the rest and the scalar task
reward prefers to move. ``--model ALGO:ZIP`` (repeatable) adds the rows of trained policies (their
deterministic actions): how much more than the rest the composite values a policy that swings.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np


def landscape(
    env_id: str,
    sigmas: list[float],
    episodes: int,
    steps: int,
    gamma: float,
    seed: int,
    models: dict[str, Any] | None = None,
) -> list[dict]:
    """
    One row per sigma, then one per model (``{label: model}``, deterministic actions): ``label``,
    ``components`` (discounted returns), ``composite``, episode ``cost``.
    """
    import gymnasium as gym

    import sb3_mpac  # noqa: F401  (registers the envs)

    env = gym.make(env_id)
    try:
        names = list(env.get_wrapper_attr("reward_names"))
    except AttributeError:
        raise ValueError(
            f"{env_id} names no reward components (reward_names): nothing to decompose"
        ) from None
    low, high = env.action_space.low, env.action_space.high
    rows = []
    policies: list[tuple[str, Any]] = [(f"{sigma:g}", sigma) for sigma in sigmas]
    policies += list((models or {}).items())
    for label, policy in policies:
        returns, costs = [], []
        for episode in range(episodes):
            rng = np.random.default_rng(seed + episode)
            obs, _ = env.reset(seed=seed + episode)
            total, cost, discount = np.zeros(len(names)), 0.0, 1.0
            for _ in range(steps):
                if isinstance(policy, float):
                    action = np.clip(policy * rng.standard_normal(env.action_space.shape), low, high)
                else:
                    action = policy.predict(obs, deterministic=True)[0]
                obs, _, terminated, truncated, info = env.step(action.astype(env.action_space.dtype))
                total += discount * np.asarray(info["vector_reward"], dtype=np.float64)
                cost += float(info.get("cost", 0.0))
                discount *= gamma
                if terminated or truncated:
                    break
            returns.append(total)
            costs.append(cost)
        mean = np.mean(returns, axis=0)
        rows.append(
            {
                "label": label,
                "names": names,
                "components": mean,
                "composite": float(mean.mean()),
                "cost": float(np.mean(costs)),
            }
        )
    env.close()
    return rows


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="CartpoleSwingup-RWRL", help="an env with info['vector_reward']")
    parser.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.3, 0.5, 1.0])
    parser.add_argument("--episodes", type=int, default=4, help="episodes per sigma (default 4)")
    parser.add_argument(
        "-n", "--steps", type=int, default=1000, help="steps per episode at most (default 1000)"
    )
    parser.add_argument("--gamma", type=float, default=0.99, help="discount of the returns (default 0.99)")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the first reset and its noise")
    parser.add_argument(
        "--model", action="append", default=[], metavar="ALGO:ZIP", help="a trained policy's row"
    )
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.episodes < 1 or args.steps < 1 or not 0 < args.gamma < 1 or min(args.sigmas) < 0:
        print("error: --episodes and -n must be >= 1, 0 < --gamma < 1, every sigma >= 0", file=sys.stderr)
        return 2
    try:
        from sb3_mpac.zoo import algo_class

        models = {}
        for spec in args.model:
            algo, sep, path = spec.partition(":")
            if not sep:
                raise ValueError(f"--model takes ALGO:ZIP (e.g. mpo:path/to/model.zip), got {spec!r}")
            models[spec] = algo_class(algo).load(path, device="cpu")
        rows = landscape(args.env, args.sigmas, args.episodes, args.steps, args.gamma, args.seed, models)
    except (ValueError, FileNotFoundError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    names = rows[0]["names"]
    print(
        f"{args.env}: a ~ N(0, sigma^2) from the start states, {args.episodes} episodes of at most "
        f"{args.steps} steps, discounted returns (gamma {args.gamma:g})\n"
    )
    print(
        "| policy (sigma or model) | " + " | ".join(names) + " | composite (equal weights) | episode cost |"
    )
    print("|---" * (len(names) + 3) + "|")
    for row in rows:
        cells = " | ".join(f"{value:.2f}" for value in row["components"])
        print(f"| {row['label']} | {cells} | {row['composite']:.2f} | {row['cost']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
