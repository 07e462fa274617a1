"""Training curves of a protocol's jobs: the evaluations made during training, per method and seed.

The Zoo's training path evaluates the policy every ``eval_freq`` steps (deterministic episodes on the
nominal env) and :class:`~sb3_mpac.evaluation.callbacks.CostEvalCallback` saves their returns and costs
in the run's ``evaluations.npz``. The run folders are large and stay out of git; this module gathers
those numbers of the finished jobs into one small table (``training_curves.csv``) and draws them
(``training_curves.png``: return and cost against training steps, one panel per method, one line per
seed), so that *how* each method got to its final policy is part of the committed record.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from sb3_mpac.evaluation.report import CSV_FLOAT_FORMAT, _plt, display_name, order_methods
from sb3_mpac.protocol import ProtocolJob

CURVE_COLUMNS = ("label", "env", "seed", "timesteps", "return", "cost", "episodes")
LEGEND_WIDTH_IN = 1.3  # the strip at the figure's right that holds the legend
TITLE_CHARS_PER_INCH = 12  # a 10-point title's characters per inch of width, with some margin


def job_evaluations(job: ProtocolJob, train_dir: str | Path) -> pd.DataFrame:
    """
    One job's training evaluations from the ``evaluations.npz`` under its Zoo run folder.

    :param job: the protocol job
    :param train_dir: the job's log folder (``<logs>/<job key>``)
    :return: one row per evaluation: the mean return and cost over its episodes (cost NaN when the
        file has no ``costs``, i.e. it was not written by ``CostEvalCallback``)
    :raises FileNotFoundError: no ``evaluations.npz`` under ``train_dir``
    :raises ValueError: more than one (which run is the job's would be a guess)
    """
    files = sorted(Path(train_dir).glob("**/evaluations.npz"))
    if not files:
        raise FileNotFoundError(f"{job.name}: no evaluations.npz under {train_dir}")
    if len(files) > 1:
        raise ValueError(
            f"{job.name}: {len(files)} evaluations.npz under {train_dir}: {[str(f) for f in files]}"
        )
    with np.load(files[0]) as data:
        timesteps, returns = data["timesteps"], data["results"]
        costs = data["costs"] if "costs" in data.files else np.full_like(returns, np.nan, dtype=float)
    return pd.DataFrame(
        {
            "label": job.label,
            "env": job.env_id,
            "seed": job.seed,
            "timesteps": timesteps.astype(int),
            "return": returns.mean(axis=1),
            "cost": costs.mean(axis=1),
            "episodes": returns.shape[1],
        },
        columns=list(CURVE_COLUMNS),
    )


def write_curves_csv(curves: pd.DataFrame, path: str | Path) -> None:
    """``training_curves.csv`` with the report's float format (6 significant digits)."""
    curves.to_csv(path, index=False, float_format=CSV_FLOAT_FORMAT)


def method_panels(methods: list[str], rows_per_method: int, panel_height: float, columns: int):
    """
    A figure with a block of ``rows_per_method`` panels stacked per method, ``columns`` methods per
    row of blocks; the slots left empty in the last row are switched off.

    :return: ``(plt, fig, panels)``, ``panels[i]`` the axes of method ``i``, top to bottom
    """
    plt = _plt()
    n_cols = min(len(methods), columns)
    n_blocks = -(-len(methods) // n_cols)
    fig, axes = plt.subplots(
        rows_per_method * n_blocks,
        n_cols,
        figsize=(2.9 * n_cols + 1.2, panel_height * rows_per_method * n_blocks),
        squeeze=False,
    )
    slots = [
        [axes[rows_per_method * (i // n_cols) + r, i % n_cols] for r in range(rows_per_method)]
        for i in range(n_blocks * n_cols)
    ]
    for empty in slots[len(methods) :]:
        for ax in empty:
            ax.axis("off")
    return plt, fig, slots[: len(methods)]


def save_with_legend(plt, fig, handles: list, labels: list[str], title: str, path: str | Path) -> None:
    """
    The legend in the strip at the figure's right, the title on top of the panels (wrapped to their
    width, so that a figure of one or two methods does not cut it or run it under the legend); saved at
    110 dpi and closed.
    """
    panels_share = 1 - LEGEND_WIDTH_IN / fig.get_figwidth()
    chars = max(20, int(panels_share * fig.get_figwidth() * TITLE_CHARS_PER_INCH))
    fig.legend(handles, labels, loc="upper right", fontsize=8)
    fig.suptitle(textwrap.fill(title, chars), fontsize=10, x=panels_share / 2)
    fig.tight_layout(rect=(0, 0, panels_share, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_training_curves(
    curves: pd.DataFrame, path: str | Path, cost_limit: float | None = None, columns: int = 5
) -> None:
    """
    Return and cost of the training evaluations against the steps: for each method (the paper's order,
    ``columns`` methods per row of panels) a return panel above a cost panel, one line per seed (one
    colour per seed in every panel); one env per figure (the first one's, when there are several).

    :param curves: the rows of :func:`job_evaluations` of the jobs to draw
    :param path: the PNG
    :param cost_limit: a dashed budget line in the cost panels
    :param columns: methods per row
    """
    if curves.empty:
        raise ValueError("No training evaluations to plot")
    env = sorted(curves["env"].unique())[0]
    sub = curves[curves["env"] == env]
    methods = order_methods(sub["label"].unique())
    seeds = sorted(sub["seed"].unique())
    plt, fig, panels = method_panels(methods, rows_per_method=2, panel_height=2.2, columns=columns)
    top = max(float(sub["return"].max()), 1.0) * 1.05
    cost_top = max(float(np.nanmax(sub["cost"].to_numpy(dtype=float), initial=0.0)), cost_limit or 0.0, 1.0)
    handles = {}
    for i, (m, (ax_return, ax_cost)) in enumerate(zip(methods, panels, strict=True)):
        for k, seed in enumerate(seeds):
            run = sub[(sub["label"] == m) & (sub["seed"] == seed)].sort_values("timesteps")
            if run.empty:
                continue
            steps, style = run["timesteps"] / 1000, dict(marker="o", ms=2.5, lw=1, color=f"C{k % 10}")
            (handles[seed],) = ax_return.plot(steps, run["return"], **style)
            ax_cost.plot(steps, run["cost"], **style)
        if cost_limit is not None:
            ax_cost.axhline(cost_limit, color="k", ls="--", lw=1)
        ax_return.set_title(display_name(m), fontsize=9)
        ax_return.set_ylim(0, top)
        ax_cost.set_ylim(0, cost_top * 1.05)
        ax_cost.set_xlabel("training steps (k)", fontsize=8)
        if i % min(len(methods), columns) == 0:
            ax_return.set_ylabel("evaluation return")
            ax_cost.set_ylabel("evaluation cost")
    labels = [f"seed {seed}" for seed in handles]
    if cost_limit is not None:
        handles["budget"] = panels[0][1].lines[-1]
        labels.append(f"budget {cost_limit:g}")
    title = f"{env}: evaluations during training (nominal env, mean over episodes)"
    save_with_legend(plt, fig, list(handles.values()), labels, title, path)
