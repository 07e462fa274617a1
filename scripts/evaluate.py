"""Evaluate every trained seed under perturbation (paper Table 4) and append the episodes to CSVs.

Example::

    python scripts/evaluate.py -f logs --algo mpac --env WalkerWalk-RWRL -o runs/results
    python scripts/evaluate.py -f logs --algo mpac mpo --env CartpoleSwingup-RWRL --levels 5 --episodes 1

Per (method, env) one CSV ``<out>/<label>_<env>.csv``, one row per episode:
``algo, env, seed, parameter, value, episode, return, cost, safe, length, reward_<name>...``.
Defaults are the paper's: 21 evenly spaced values of the Table 4 range (nominal included),
3 deterministic episodes per value, safe = cost <= 100. Rows already in the CSV are not
redone, so an interrupted evaluation resumes. Work is spread over ``--n-jobs`` processes.

``--max-episode-steps`` (quick checks) cuts episodes; cut shorter than the env's own length
(1000 steps for the RWRL tasks), ``safe`` is judged against the budget scaled to the cut,
``cost <= B * cut / length`` (2 for 20 of 1000 steps): a warning says so, and
``<label>_<env>.settings.json`` records that budget as ``effective_cost_limit``.
"""

from __future__ import annotations

import argparse
import os
import sys

from sb3_mpac.evaluation.perturbed import (
    DEFAULT_COST_LIMIT,
    DEFAULT_EPISODES,
    DEFAULT_EVAL_SEED,
    DEFAULT_LEVELS,
    csv_path,
)


def build_parser() -> argparse.ArgumentParser:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("-f", "--folder", default="logs", help="RL Zoo log folder (default: logs)")
    parser.add_argument(
        "--algo", nargs="+", required=True, help="Zoo algo name(s): mpac mpo crpo vdsafe ramu dr ..."
    )
    parser.add_argument("--env", nargs="+", required=True, help="env id(s)")
    parser.add_argument(
        "--label", default=None, help="method name in the CSV (one --algo only), e.g. mpac_fixed"
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=None, help="only these training seeds")
    parser.add_argument(
        "--levels",
        type=int,
        default=DEFAULT_LEVELS,
        help="evenly spaced perturbation values (default: 21); the nominal value is added when they "
        "miss it (an even N gives N + 1)",
    )
    parser.add_argument(
        "--episodes", type=int, default=DEFAULT_EPISODES, help="episodes per value (default: 3)"
    )
    parser.add_argument("-o", "--out", default="runs/results", help="results folder (default: runs/results)")
    parser.add_argument(
        "--n-jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: cores)"
    )
    parser.add_argument(
        "--cost-limit",
        type=float,
        default=DEFAULT_COST_LIMIT,
        help="budget B of a full episode: safe = cost <= B (default: 100)",
    )
    parser.add_argument(
        "--eval-seed", type=int, default=DEFAULT_EVAL_SEED, help="episode k resets with seed+k"
    )
    parser.add_argument(
        "--max-episode-steps",
        type=int,
        default=None,
        help="cut episodes (quick checks only); safe is then judged against B scaled to the cut, "
        "B * steps / the env's episode length",
    )
    parser.add_argument("--parameter", default=None, help="sweep this parameter instead of Table 4's")
    parser.add_argument(
        "--range", nargs=2, type=float, default=None, metavar=("LOW", "HIGH"), help="its range"
    )
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--load-best", action="store_true", help="evaluate best_model.zip instead of the final model"
    )
    which.add_argument(
        "--load-best-feasible",
        action="store_true",
        help="evaluate best_feasible_model.zip (the best training evaluation within the budget; "
        "train.py --eval-cost-limit) instead of the final model",
    )
    parser.add_argument("--device", default="cpu", help="torch device of the policies (default: cpu)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import gymnasium as gym
    import rl_zoo3

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.envs import RWRL_IDS
    from sb3_mpac.evaluation.perturbed import evaluate_runs, find_trained_runs
    from sb3_mpac.zoo import register_zoo_algos

    algos = register_zoo_algos()
    try:
        if args.label is not None and len(args.algo) != 1:
            raise ValueError(f"--label names one method; got --algo {args.algo}")
        for algo in args.algo:
            if algo not in algos:
                raise ValueError(f"Unknown algo {algo!r}; valid: {', '.join(sorted(rl_zoo3.ALGOS))}")
        for env_id in args.env:
            if env_id not in gym.envs.registry:
                raise ValueError(f"Unknown env {env_id!r}; the paper's envs are {', '.join(RWRL_IDS)}")
        runs = [
            run
            for algo in args.algo
            for env_id in args.env
            for run in find_trained_runs(
                args.folder,
                algo,
                env_id,
                args.seeds,
                args.load_best,
                args.label,
                load_best_feasible=args.load_best_feasible,
            )
        ]
        print(
            f"Evaluating {len(runs)} trained runs: "
            + ", ".join(f"{r.algo}/{r.env_id}/seed {r.seed}" for r in runs)
        )
        counts = evaluate_runs(
            runs,
            args.out,
            levels=args.levels,
            episodes=args.episodes,
            n_jobs=args.n_jobs,
            cost_limit=args.cost_limit,
            eval_seed=args.eval_seed,
            max_episode_steps=args.max_episode_steps,
            parameter=args.parameter,
            value_range=args.range,
            device=args.device,
            progress=not args.no_progress,
        )
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    files = sorted({str(csv_path(args.out, r.label, r.env_id)) for r in runs})
    print(f"Wrote {counts['written']} episodes ({counts['skipped']} already there) to {', '.join(files)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
