"""Which policy's cost a trained model's constraint estimate measures: the exploring or the deterministic.

Example::

    python scripts/cost_estimate_check.py --algo mpac --env CartpoleSwingup-RWRL \\
        --model logs/mpac/CartpoleSwingup-RWRL_1/CartpoleSwingup-RWRL.zip --episodes 3

The model acts for ``--episodes`` episodes twice: with its mean action (``predict(deterministic=True)``,
the policy the Zoo evaluates and users deploy) and with sampled actions (the exploring policy that
collects its training data). At every visited state the script takes the model's constraint estimate
``Q_c(s, mean action)`` (the cost head, twins reduced as in training: the quantity
``constraint_states="recent"`` compares with the budget) and the discounted cost that actually followed,
``sum_k gamma^k c_{t+k}``, over the states at least ``--tail`` steps before the episode's end (so the cut
at the end biases the realized sum by at most ``gamma^tail``). Printed: one markdown row per policy with
its episode cost, the mean estimate and the mean realized discounted cost over those states, and the
discounted budget. The estimate matches the policy whose cost the critic learned: the sampled one's
with ``cost_target_action="sampled"``, the mean one's with ``"mean"``.

With ``--parameter NAME --values V1,V2,...`` the same rows are printed for each perturbed model (the
evaluation grid's env, ``perturbed.make_eval_env``), beside the estimate at the episodes' first state and
the discounted cost that followed it: the observation does not show the perturbation, so the critic's
estimate is one number per state for every model, and these rows say which models' cost it covers (for a
robust cost critic, how far its uncertainty set reaches)::

    python scripts/cost_estimate_check.py --algo mpac --env CartpoleSwingup-RWRL \
        --model logs/mpac/CartpoleSwingup-RWRL_1/CartpoleSwingup-RWRL.zip \
        --parameter pole_length --values 0.75,0.875,1.0,1.125,1.25
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np


def discounted_to_go(costs: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = sum_k gamma^k c_{t+k}`` of one episode's per-step costs (the sum ends with the episode)."""
    out = np.zeros(len(costs))
    running = 0.0
    for t in range(len(costs) - 1, -1, -1):
        running = costs[t] + gamma * running
        out[t] = running
    return out


def rollout(model: Any, env: Any, seed: int, deterministic: bool) -> tuple[np.ndarray, np.ndarray]:
    """One episode of ``model``: the observations it acted on and the per-step costs."""
    obs, _ = env.reset(seed=seed)
    states, costs = [], []
    while True:
        action, _ = model.predict(obs, deterministic=deterministic)
        states.append(obs)
        obs, _, terminated, truncated, info = env.step(action)
        costs.append(float(info.get("cost", 0.0)))
        if terminated or truncated:
            return np.asarray(states), np.asarray(costs)


def cost_estimates(model: Any, states: np.ndarray) -> np.ndarray:
    """The model's ``Q_c(s, mean action)`` at each state, as its constraint estimate takes it."""
    import torch as th

    with th.no_grad():
        obs = model.policy.obs_features(th.as_tensor(states, dtype=th.float32, device=model.device))
        return model.mean_action_cost(obs).cpu().numpy()


def policy_row(
    model: Any, env: Any, name: str, deterministic: bool, episodes: int, seed: int, tail: int
) -> str:
    """One row of the table: ``episodes`` episodes of one policy (mean or sampled actions) on ``env``."""
    episode_costs, estimates, realized = [], [], []
    for episode in range(episodes):
        states, costs = rollout(model, env, seed + episode, deterministic)
        keep = len(costs) - tail
        if keep < 1:
            raise ValueError(f"--tail {tail} leaves no state of a {len(costs)}-step episode")
        episode_costs.append(costs.sum())
        estimates.append(cost_estimates(model, states[:keep]))
        realized.append(discounted_to_go(costs, model.gamma)[:keep])
    return (
        f"| {name} | {'mean (evaluated)' if deterministic else 'sampled (exploring)'} "
        f"| {np.mean(episode_costs):.1f} | {np.concatenate(estimates).mean():.2f} "
        f"| {np.concatenate(realized).mean():.2f} "
        f"| {np.mean([e[0] for e in estimates]):.2f} | {np.mean([r[0] for r in realized]):.2f} "
        f"| {float(model.cost_budget):.2f} |"
    )


def check_table(
    model: Any,
    env_id: str,
    episodes: int,
    seed: int,
    tail: int,
    parameter: str | None = None,
    values: Sequence[float] = (),
) -> str:
    """The markdown table described in the module docstring (one block of rows per perturbed model)."""
    import gymnasium as gym
    import torch as th

    from sb3_mpac.evaluation.perturbed import make_eval_env

    models: list[tuple[str, Any]] = [("nominal", None)]
    if parameter is not None:
        models = [(f"{parameter}={value:g}", value) for value in values]
    rows = [
        "| model | actions | episode cost | estimate Q_c(s, mean action) | realized discounted cost "
        "| estimate at s0 | realized from s0 | discounted budget |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, value in models:
        th.manual_seed(seed)  # (the sampled actions: the same draws for every model)
        env = gym.make(env_id) if value is None else make_eval_env(env_id, parameter, value)
        try:
            rows += [policy_row(model, env, name, det, episodes, seed, tail) for det in (True, False)]
        finally:
            env.close()
    return "\n".join(rows)


def parse_values(text: str) -> list[float]:
    """``--values``: comma-separated finite numbers, e.g. ``0.75,1.0,1.25``."""
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        message = f"--values must be comma-separated numbers (e.g. 0.75,1.0,1.25), got {text!r}"
        raise ValueError(message) from None
    if not values or not all(np.isfinite(values)):
        raise ValueError(f"--values must be comma-separated finite numbers (e.g. 0.75,1.25), got {text!r}")
    return values


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and print the table."""
    from sb3_mpac.zoo import ZOO_ALGO_NAMES, algo_class

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--algo", required=True, choices=ZOO_ALGO_NAMES, help="algo of the model (an MPAC class)"
    )
    parser.add_argument("--model", required=True, help="its saved zip")
    parser.add_argument("--env", required=True, help="environment id, e.g. CartpoleSwingup-RWRL")
    parser.add_argument("--episodes", type=int, default=3, help="episodes per policy (default 3)")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the first reset (default 1000)")
    parser.add_argument(
        "--tail", type=int, default=500, help="steps left out at each episode's end (default 500)"
    )
    parser.add_argument(
        "--parameter", help="a physical parameter to perturb (e.g. pole_length); needs --values"
    )
    parser.add_argument("--values", help="its values, comma-separated (e.g. 0.75,1.0,1.25)")
    parser.add_argument("--device", default="cpu", help="PyTorch device (default cpu)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.mpac import MPAC

    try:
        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        if args.tail < 0:
            raise ValueError(f"--tail must be >= 0 steps, got {args.tail}")
        if (args.parameter is None) != (args.values is None):
            raise ValueError("--parameter and --values go together (--parameter pole_length --values 0.75)")
        values = [] if args.values is None else parse_values(args.values)
        model = algo_class(args.algo).load(args.model, device=args.device)
        if not isinstance(model, MPAC):
            raise ValueError(f"--algo {args.algo} has no cost critic (expected one of the MPAC classes)")
        table = check_table(model, args.env, args.episodes, args.seed, args.tail, args.parameter, values)
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(
        f"{args.algo} {args.model} on {args.env}, {args.episodes} episodes per policy "
        f"(cost_target_action={model.cost_target_action!r}; the model's own constraint estimate is "
        f"constraint_states={model.constraint_states!r}):\n"
    )
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
