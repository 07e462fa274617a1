"""SB3's ``EvalCallback`` with the episode cost: ``eval/mean_cost`` and the costs in ``evaluations.npz``.

:class:`CostEvalCallback` is what ``scripts/train.py`` (the RL Zoo path) evaluates with; it works
in plain SB3 code the same way::

    from sb3_mpac.evaluation.callbacks import CostEvalCallback
    eval_callback = CostEvalCallback(eval_env, eval_freq=10_000, n_eval_episodes=3, log_path="logs")
    model.learn(100_000, callback=eval_callback)

With ``cost_limit`` (the budget B of an evaluation episode) and ``best_model_save_path`` it also keeps
the policy a constrained selection would deploy: ``best_feasible_model.zip``, the evaluation with the
highest mean return among those whose mean episode cost is within B (while no evaluation has been
within B, the one with the lowest mean cost). SB3's ``best_model.zip`` (highest return, whatever it
cost) is kept as before. ``scripts/evaluate.py --load-best-feasible`` evaluates it on the perturbed grid.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import EvalCallback

#: the file :class:`CostEvalCallback` saves the best evaluation within the budget to
BEST_FEASIBLE_MODEL = "best_feasible_model.zip"
#: the method label of that model's rows in a protocol's results (``evaluation.best_feasible``)
SELECTED_SUFFIX = "_selected"


def selection_key(mean_return: float, mean_cost: float, cost_limit: float) -> tuple[int, float]:
    """
    How evaluations rank for the constrained selection: within the budget (``mean_cost <= cost_limit``)
    before over it; within it by return, over it by cost (the cheapest first). Larger is better.

    :param mean_return: an evaluation's mean episode return
    :param mean_cost: its mean episode cost
    :param cost_limit: the budget B of an episode
    :return: ``(1, mean_return)`` within the budget, ``(0, -mean_cost)`` over it
    """
    return (1, float(mean_return)) if mean_cost <= cost_limit else (0, -float(mean_cost))


class CostEvalCallback(EvalCallback):
    """
    ``EvalCallback`` that also sums ``info["cost"]`` over each evaluation episode.

    Per evaluation it records ``eval/mean_cost`` (logger; dumped with ``eval/mean_reward``), prints
    the mean cost with ``verbose >= 1`` and, with a ``log_path``, adds ``costs`` (one row of episode
    costs per evaluation, like ``results``) to ``evaluations.npz``. Episodes are counted as
    ``evaluate_policy`` counts them (at ``Monitor``'s episode ends when the eval env has one). An env
    step without ``info["cost"]`` counts 0 (an env without a cost has cost 0).

    With a ``cost_limit`` it also ranks each evaluation by :func:`selection_key` and, when one ranks
    above every earlier one, saves the model to ``<best_model_save_path>/best_feasible_model.zip`` (with
    a save path) and logs ``eval/best_feasible_return`` and ``eval/best_feasible_cost``; the attributes
    ``best_feasible_return``, ``best_feasible_cost`` and ``best_feasible_timestep`` say which evaluation
    it is (``None`` before the first).

    :param args: :class:`~stable_baselines3.common.callbacks.EvalCallback` arguments
    :param cost_limit: the budget B of an evaluation episode (None: no constrained selection)
    :param kwargs: :class:`~stable_baselines3.common.callbacks.EvalCallback` keyword arguments
    """

    def __init__(self, *args: Any, cost_limit: float | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.cost_limit = check_cost_limit(cost_limit)
        self.best_feasible_return: float | None = None
        self.best_feasible_cost: float | None = None
        self.best_feasible_timestep: int | None = None
        self.evaluations_costs: list[list[float]] = []
        self._episode_costs: list[float] = []
        self._running_costs = np.zeros(self.eval_env.num_envs)

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        """Per env step of an evaluation (``evaluate_policy``'s callback): the success flag and the cost."""
        super()._log_success_callback(locals_, globals_)
        index, info = locals_["i"], locals_["info"]
        self._running_costs[index] += float(info.get("cost", 0.0))
        if locals_["done"]:
            # evaluate_policy counts an episode at a done only with Monitor's "episode" when monitored
            if not locals_.get("is_monitor_wrapped", False) or "episode" in info:
                self._episode_costs.append(float(self._running_costs[index]))
                if len(self._episode_costs) == self.n_eval_episodes:
                    # the last episode of this evaluation: recorded before EvalCallback dumps the logger
                    self.logger.record("eval/mean_cost", float(np.mean(self._episode_costs)))
            self._running_costs[index] = 0.0

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            self._episode_costs = []
            self._running_costs[:] = 0.0
        continue_training = super()._on_step()
        if evaluating:
            costs = list(self._episode_costs)
            if self.verbose >= 1 and costs:
                print(f"Episode cost: {np.mean(costs):.2f} +/- {np.std(costs):.2f}")
            if self.log_path is not None:
                self.evaluations_costs.append(costs)
                # EvalCallback has just written the file: write it again with the costs added
                extra = {"successes": self.evaluations_successes} if self.evaluations_successes else {}
                np.savez(
                    self.log_path,
                    timesteps=self.evaluations_timesteps,
                    results=self.evaluations_results,
                    ep_lengths=self.evaluations_length,
                    costs=self.evaluations_costs,
                    **extra,
                )
            if self.cost_limit is not None and costs:
                self._select(float(self.last_mean_reward), float(np.mean(costs)))
        return continue_training

    def _select(self, mean_return: float, mean_cost: float) -> None:
        """Keep this evaluation's model if it ranks above the best so far (:func:`selection_key`)."""
        assert self.cost_limit is not None
        key = selection_key(mean_return, mean_cost, self.cost_limit)
        if self.best_feasible_return is not None:
            best = selection_key(self.best_feasible_return, self.best_feasible_cost, self.cost_limit)
            if key <= best:
                return
        self.best_feasible_return, self.best_feasible_cost = mean_return, mean_cost
        self.best_feasible_timestep = int(self.num_timesteps)
        self.logger.record("eval/best_feasible_return", mean_return)
        self.logger.record("eval/best_feasible_cost", mean_cost)
        if self.best_model_save_path is not None:
            self.model.save(os.path.join(self.best_model_save_path, BEST_FEASIBLE_MODEL))
        if self.verbose >= 1:
            within = "within" if mean_cost <= self.cost_limit else "over (none within yet)"
            budget = f"B={self.cost_limit:g}"
            print(f"New best feasible: return {mean_return:.2f} at cost {mean_cost:.2f}, {within} {budget}")


def check_cost_limit(cost_limit: float | None) -> float | None:
    """``cost_limit`` as a float (``None`` stays ``None``); ``ValueError`` for a value that is not >= 0."""
    if cost_limit is None:
        return None
    number = isinstance(cost_limit, int | float) and not isinstance(cost_limit, bool)
    if not number or not math.isfinite(cost_limit) or cost_limit < 0:
        raise ValueError(
            f"cost_limit={cost_limit!r}: expected a finite number >= 0 (the budget B of an episode) or None"
        )
    return float(cost_limit)


def best_feasible_evaluation(path: str | os.PathLike, cost_limit: float) -> dict[str, Any] | None:
    """
    Which evaluation of an ``evaluations.npz`` (written by :class:`CostEvalCallback`) the constrained
    selection picks: the first of the highest :func:`selection_key`, as the callback keeps it.

    :param path: the ``evaluations.npz``
    :param cost_limit: the budget B of an episode
    :return: ``{"timestep", "mean_return", "mean_cost", "within_budget"}``, or ``None`` when the file
        has no evaluation with costs
    """
    limit = check_cost_limit(cost_limit)
    assert limit is not None
    with np.load(path) as data:
        if "costs" not in data.files or len(data["timesteps"]) == 0:
            return None
        returns = data["results"].mean(axis=1)
        costs = data["costs"].mean(axis=1)
        timesteps = data["timesteps"]
    keys = [selection_key(r, c, limit) for r, c in zip(returns, costs, strict=True)]
    best = max(range(len(keys)), key=lambda i: (keys[i], -i))
    return {
        "timestep": int(timesteps[best]),
        "mean_return": float(returns[best]),
        "mean_cost": float(costs[best]),
        "within_budget": bool(costs[best] <= limit),
    }
