"""SB3's ``EvalCallback`` with the episode cost: ``eval/mean_cost`` and the costs in ``evaluations.npz``.

:class:`CostEvalCallback` is what ``scripts/train.py`` (the RL Zoo path) evaluates with; it works
in plain SB3 code the same way::

    from sb3_mpac.evaluation.callbacks import CostEvalCallback
    eval_callback = CostEvalCallback(eval_env, eval_freq=10_000, n_eval_episodes=3, log_path="logs")
    model.learn(100_000, callback=eval_callback)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import EvalCallback


class CostEvalCallback(EvalCallback):
    """
    ``EvalCallback`` that also sums ``info["cost"]`` over each evaluation episode.

    Per evaluation it records ``eval/mean_cost`` (logger; dumped with ``eval/mean_reward``), prints
    the mean cost with ``verbose >= 1`` and, with a ``log_path``, adds ``costs`` (one row of episode
    costs per evaluation, like ``results``) to ``evaluations.npz``. Episodes are counted as
    ``evaluate_policy`` counts them (at ``Monitor``'s episode ends when the eval env has one). An env
    step without ``info["cost"]`` counts 0 (an env without a cost has cost 0).

    :param args: :class:`~stable_baselines3.common.callbacks.EvalCallback` arguments
    :param kwargs: :class:`~stable_baselines3.common.callbacks.EvalCallback` keyword arguments
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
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
        return continue_training
