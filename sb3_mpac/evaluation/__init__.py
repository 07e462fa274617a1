"""Perturbed evaluation (Table 4 grid -> CSV rows) and the paper's report (Table 1, Figures 1-5).

``report`` imports pandas, matplotlib and rliable: import it as ``sb3_mpac.evaluation.report``
when needed; ``perturbed`` only needs the package's own dependencies. ``callbacks`` holds
:class:`CostEvalCallback` (SB3's ``EvalCallback`` with the episode cost).
"""

from sb3_mpac.evaluation.callbacks import CostEvalCallback
from sb3_mpac.evaluation.perturbed import (
    BASE_COLUMNS,
    DEFAULT_COST_LIMIT,
    DEFAULT_EPISODES,
    DEFAULT_LEVELS,
    TrainedRun,
    evaluate_runs,
    find_trained_runs,
    perturbation_values,
    run_episode,
)

__all__ = [
    "BASE_COLUMNS",
    "CostEvalCallback",
    "DEFAULT_COST_LIMIT",
    "DEFAULT_EPISODES",
    "DEFAULT_LEVELS",
    "TrainedRun",
    "evaluate_runs",
    "find_trained_runs",
    "perturbation_values",
    "run_episode",
]
