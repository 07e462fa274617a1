"""The paper's report from perturbed-evaluation CSVs (Section 6, Table 1, Figures 1-5).

Statistics follow Agarwal et al. (2021) through ``rliable``:

- A *cell* is one (method, env, training seed, perturbation value): the mean over its
  deterministic episodes of the return and the cost, and the fraction of its episodes with
  ``cost <= budget``.
  The flag is recomputed from the cost with the report's budget (``--cost-limit``, default
  100 like evaluate's), not read from the CSV's ``safe`` column.
- Normalization (Table 1): each cell's return and cost are divided by the reference
  method's (MPO's) mean over seeds on the *same env and perturbation value*. A missing
  reference raises ``ValueError``; a reference mean of 0 leaves that value's normalized
  score undefined, and those cells are left out and listed in the report.
- Aggregation over envs: envs are the tasks (strata), the seed x perturbation cells of an
  env are its runs. Reward and cost use the interquartile mean (``rliable.metrics.aggregate_iqm``),
  the safety rate the mean over the same pooled cells (the % of episodes when every cell has
  the same number of episodes), each with a 95% stratified-bootstrap confidence interval
  (``rliable.library.get_interval_estimates``; the runs of each env are resampled
  independently, so envs may hold different numbers of cells).
- Ranks (Figures 2 and 5): within each (env, value) seen by every method, methods are ranked
  by their mean return over seeds (1 = highest) and by their mean cost (1 = lowest).
- The nominal task: each training seed's mean return and cost at the unperturbed value of the
  tested parameter (``nominal.csv``, and a table in ``report.md``), and how many seeds keep the
  budget there.
- Beside the paper (``paper_comparison.md``, and a section of ``report.md``): the Table 1 rows next to
  the paper's Table 1 (:data:`PAPER_TABLE1`; its five tasks at its scale), and the nominal returns
  and costs per seed.
- Dynamic vs fixed weights (Figure 3): a method labelled ``<name>_fixed`` (evaluate with
  ``--label mpac_fixed`` a run trained with ``-params weighting:"'fixed'"``) is paired with
  ``<name>``, and one labelled ``<name>_influence`` (influence weights) with a fixed-weight
  ``<name>`` (as ``protocols/cpu_cartpole_v2.yml``'s ``mpac_influence`` and ``mpac``); without such
  a pair, ``mpac`` is paired with ``vdsafe`` (the paper's fixed-weight value decomposition, which
  also lacks MPAC's robust critics).
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sb3_mpac.evaluation.callbacks import SELECTED_SUFFIX
from sb3_mpac.evaluation.perturbed import (
    BASE_COLUMNS,
    DEFAULT_COST_LIMIT,
    KEY_COLUMNS,
    list_result_files,
    read_settings,
)
from sb3_mpac.zoo import ZOO_ALGO_NAMES

#: the paper's Table 1 order and names; other labels follow, sorted, under their own name
METHOD_ORDER: tuple[str, ...] = ZOO_ALGO_NAMES
DISPLAY_NAMES: dict[str, str] = {
    "mpo": "MPO",
    "crpo": "CRPO",
    "dr": "Domain Rand",
    "vdsafe": "VD-Safe",
    "ramu": "RAMU",
    "mpac": "MPAC",
    "mpac_paper": "MPAC (paper)",
    "mpac_fixed": "MPAC (fixed weights)",
    # the other ablations of protocols/*.yml (scripts/reproduce.py)
    "mpac_nonrobust": "MPAC (non-robust)",
    "mpac_cost_expectation": "MPAC (cost expectation)",
    "mpac_influence": "MPAC (influence weights)",
}
#: the paper's Table 1 (five RWRL tasks, perturbed): safety rate %, reward and cost normalized to MPO
PAPER_TABLE1: dict[str, tuple[float, float, float]] = {
    "mpo": (6.9, 1.00, 1.00),
    "crpo": (52.1, 0.88, 0.83),
    "dr": (7.8, 1.10, 1.02),
    "vdsafe": (71.3, 0.96, 0.18),
    "ramu": (26.7, 1.10, 0.64),
    "mpac": (62.3, 1.16, 0.23),
    "mpac_paper": (62.3, 1.16, 0.23),  # the same paper row: mpac_paper is the paper's configuration
}
FIGURES: dict[str, str] = {
    "fig1": "fig1_iqm.png",
    "fig2": "fig2_rank_distribution.png",
    "fig3": "fig3_dynamic_vs_fixed.png",
    "fig4": "fig4_robustness.png",
    "fig5": "fig5_rank_by_env.png",
}
_NUMERIC = ("seed", "value", "episode", "return", "cost")
#: 6 significant digits in the report CSVs: the same bytes on machines whose float sums differ in the last bit
CSV_FLOAT_FORMAT = "%.6g"


def display_name(label: str) -> str:
    """The paper's name of a method label (the label itself when unknown); ``<label>_selected`` is
    ``<name> (selected)``."""
    if label.endswith(SELECTED_SUFFIX) and label not in DISPLAY_NAMES:
        return f"{display_name(label[: -len(SELECTED_SUFFIX)])} (selected)"
    return DISPLAY_NAMES.get(label, label)


def order_methods(labels: Sequence[str]) -> list[str]:
    """Method labels in the paper's Table 1 order, unknown ones after, sorted; each ``<label>_selected``
    right after its ``<label>``."""
    labels = list(dict.fromkeys(labels))
    selected = {m for m in labels if m.endswith(SELECTED_SUFFIX) and m[: -len(SELECTED_SUFFIX)] in labels}
    base = [m for m in labels if m not in selected]
    known = [m for m in METHOD_ORDER if m in base]
    ordered = known + sorted(m for m in base if m not in METHOD_ORDER)
    return [n for m in ordered for n in (m, f"{m}{SELECTED_SUFFIX}") if n == m or n in selected]


def _rliable():
    try:
        from rliable import library, metrics
    except (ImportError, TypeError) as e:  # arch 7.x fails to import under pandas 3 with a TypeError
        raise ImportError(
            "rliable's bootstrap could not be imported. rliable 1.2 needs arch < 8 (arch 8 dropped the "
            "random_state argument rliable passes), and arch 7.x needs pandas < 3: "
            "pip install 'pandas>=2.2,<3' 'arch<8'"
        ) from e
    return library, metrics


# --------------------------------------------------------------------------- loading
def load_results(
    paths: Sequence[str | os.PathLike] | str | os.PathLike, skip_bad_rows: bool = False
) -> pd.DataFrame:
    """
    Read and check results CSVs (files or folders, searched recursively for ``*.csv``).

    Every row must hold the key columns, finite numbers for seed/value/episode/return/cost,
    ``cost >= 0``, and no two rows may share ``(algo, env, seed, parameter, value, episode)``.
    Files whose episodes were cut at different lengths (``max_episode_steps`` in their settings
    files, see ``perturbed.check_settings``) are refused; cut episodes warn (quick checks).

    :param paths: result files or folders
    :param skip_bad_rows: drop malformed and duplicate rows (each one reported on stdout)
        instead of raising ``ValueError``
    :return: one frame, one row per episode
    """
    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    files: list[Path] = []
    for path in paths:
        if not Path(path).exists():
            raise ValueError(f"Results path {path} does not exist")
        files += list_result_files(path)
    if not files:
        raise ValueError(f"No *.csv results under {[str(p) for p in paths]}")
    _check_episode_lengths(files)
    frames, problems = [], []
    for file in files:
        with open(file, newline="") as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            missing = [c for c in BASE_COLUMNS if c not in header and c not in ("safe", "length")]
            if missing:
                raise ValueError(f"{file}: missing columns {missing}; header is {header}")
            good = []
            for row in reader:
                reason = _check_row(row)
                if reason is None:
                    good.append(row)
                else:
                    problems.append(f"{file} line {reader.line_num}: {reason}")
        if good:
            frame = pd.DataFrame(good)
            frame["file"] = str(file)
            frames.append(frame)
    if not frames:
        raise ValueError(f"No valid rows in {[str(f) for f in files]}: {problems[:5]}")
    data = pd.concat(frames, ignore_index=True)
    for name in _NUMERIC:
        data[name] = pd.to_numeric(data[name])
    data["seed"] = data["seed"].astype(int)
    data["episode"] = data["episode"].astype(int)
    for name in data.columns:
        if name.startswith("reward_"):
            data[name] = pd.to_numeric(data[name], errors="coerce")
    duplicated = data.duplicated(list(KEY_COLUMNS), keep="first")
    for _, row in data[duplicated].iterrows():
        key = ", ".join(f"{k}={row[k]}" for k in KEY_COLUMNS)
        problems.append(f"{row['file']}: duplicate episode ({key})")
    if problems:
        if not skip_bad_rows:
            shown = "\n  ".join(problems[:20])
            more = f"\n  ... and {len(problems) - 20} more" if len(problems) > 20 else ""
            raise ValueError(
                f"{len(problems)} malformed or duplicate result rows (pass skip_bad_rows / --skip-bad-rows "
                f"to drop them):\n  {shown}{more}"
            )
        print(f"Skipped {len(problems)} malformed or duplicate rows:")
        for problem in problems:
            print(f"  {problem}")
        data = data[~duplicated]
    params = data.groupby("env")["parameter"].unique()
    mixed = {env: list(p) for env, p in params.items() if len(p) > 1}
    if mixed:
        raise ValueError(
            f"Each env must be evaluated on one parameter; found {mixed}. Report them separately."
        )
    return data.reset_index(drop=True)


def _check_episode_lengths(files: Sequence[Path]) -> None:
    """Refuse results whose episodes were cut at different lengths; warn about cut ones."""
    cuts: dict[Path, int | None] = {}
    for file in files:
        settings = read_settings(file)
        if settings is not None:
            cuts[file] = settings.get("max_episode_steps")
    if len(set(cuts.values())) > 1:
        listed = "; ".join(f"{file}: {cut}" for file, cut in cuts.items())
        raise ValueError(
            f"Results cut at different episode lengths (max_episode_steps) cannot be compared: {listed}. "
            "Evaluate them again with the same settings, or report them separately"
        )
    cut = {value for value in cuts.values() if value is not None}
    if cut:
        warnings.warn(
            f"These results' episodes were cut at {cut.pop()} steps (evaluate.py --max-episode-steps, a "
            "quick check): returns and costs are not those of full episodes",
            stacklevel=3,
        )


def _check_row(row: dict[str, Any]) -> str | None:
    if None in row:
        return f"more fields than the header ({row[None]!r})"
    for name in KEY_COLUMNS + ("return", "cost"):
        if row.get(name) in (None, ""):
            return f"empty {name!r}"
    for name in _NUMERIC:
        try:
            number = float(row[name])
        except ValueError:
            return f"{name}={row[name]!r} is not a number"
        if not math.isfinite(number):
            return f"{name}={row[name]!r} is not finite"
        if name in ("seed", "episode") and number != int(number):
            return f"{name}={row[name]!r} is not an integer"
    if float(row["cost"]) < 0:
        return f"cost={row['cost']!r} is negative"
    return None


# --------------------------------------------------------------------------- statistics
def episode_cells(data: pd.DataFrame, cost_limit: float = DEFAULT_COST_LIMIT) -> pd.DataFrame:
    """
    One row per (algo, env, seed, value): mean return, mean cost, fraction safe, episodes.

    :param data: from :func:`load_results`
    :param cost_limit: the episode budget B (safe iff ``cost <= B``)
    """
    if cost_limit < 0:
        raise ValueError(f"cost_limit must be >= 0, got {cost_limit}")
    frame = data.assign(safe_b=(data["cost"] <= cost_limit).astype(float))
    return (
        frame.groupby(["algo", "env", "parameter", "seed", "value"], as_index=False)
        .agg(
            ret=("return", "mean"),
            cost=("cost", "mean"),
            safe=("safe_b", "mean"),
            episodes=("episode", "size"),
        )
        .rename(columns={"ret": "return"})
    )


def normalize_cells(cells: pd.DataFrame, reference: str = "mpo") -> tuple[pd.DataFrame, list[str]]:
    """
    Divide each cell's return and cost by the reference method's mean over seeds on the same
    env and perturbation value (Table 1: "normalized to MPO").

    :param cells: from :func:`episode_cells`
    :param reference: the reference method label
    :return: ``(cells with norm_return / norm_cost columns, notes on undefined normalizations)``
    """
    methods = sorted(cells["algo"].unique())
    if reference not in methods:
        raise ValueError(
            f"Cannot normalize: no results for the reference method {reference!r} "
            f"(methods found: {methods}). Evaluate {reference} on the same envs and values, or pick "
            f"another reference (report.py --reference)."
        )
    ref = (
        cells[cells["algo"] == reference]
        .groupby(["env", "value"])[["return", "cost"]]
        .mean()
        .rename(columns={"return": "ref_return", "cost": "ref_cost"})
    )
    merged = cells.merge(ref, left_on=["env", "value"], right_index=True, how="left")
    lacking = merged[merged["ref_return"].isna()]
    if len(lacking):
        pairs = lacking.groupby(["env", "value"])["algo"].unique()
        listed = "; ".join(
            f"{env} value {value:g} (needed by {sorted(a)})" for (env, value), a in pairs.items()
        )
        raise ValueError(f"Cannot normalize: the reference {reference!r} has no results for {listed}")
    notes = []
    for column in ("return", "cost"):
        zero = merged[f"ref_{column}"].abs() <= 1e-12
        merged[f"norm_{column}"] = np.where(
            zero, np.nan, merged[column] / merged[f"ref_{column}"].where(~zero, 1.0)
        )
        for env, value in sorted(set(zip(merged.loc[zero, "env"], merged.loc[zero, "value"], strict=True))):
            notes.append(
                f"{reference} mean {column} is 0 on {env} at value {value:g}: normalized {column} "
                "undefined there, those cells are left out of the normalized aggregate"
            )
    return merged, notes


@dataclass
class Estimate:
    """A point estimate with its 95% confidence interval."""

    point: float
    low: float
    high: float

    def fmt(self, scale: float = 1.0, digits: int = 2) -> str:
        """``point [low, high]`` as text."""
        if math.isnan(self.point):
            return "n/a"
        return (
            f"{self.point * scale:.{digits}f} [{self.low * scale:.{digits}f}, {self.high * scale:.{digits}f}]"
        )


@dataclass
class MethodSummary:
    """Table 1 row of one method and what it rests on."""

    method: str
    safety: Estimate
    reward: Estimate
    cost: Estimate
    envs: list[str] = field(default_factory=list)
    seeds: dict[str, list[int]] = field(default_factory=dict)
    n_values: dict[str, int] = field(default_factory=dict)
    n_cells: int = 0
    n_episodes: int = 0


def _per_env_arrays(cells: pd.DataFrame, column: str) -> list[np.ndarray]:
    arrays = []
    for _, group in cells.groupby("env"):
        values = group[column].to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        if len(values):
            arrays.append(values.reshape(-1, 1))  # (runs = seed x value cells, 1 task)
    return arrays


def interval_estimates(
    scores: dict[str, list[np.ndarray]], statistic: str, reps: int = 2000, seed: int = 0
) -> dict[str, Estimate]:
    """
    rliable's stratified-bootstrap estimate of the IQM or mean over all runs of all tasks.

    :param scores: method -> one ``(runs, 1)`` array per env (envs may differ in runs)
    :param statistic: ``"iqm"`` or ``"mean"``
    :param reps: bootstrap replications
    :param seed: seed of numpy's global generator, which rliable's resampling draws from
    :return: method -> estimate (NaN when a method has no scores)
    """
    library, metrics = _rliable()
    # IQM pools every run of every task (rliable's definition); the mean pools the same way so the
    # safety rate is the % of all cells (= of all episodes when cells hold equal episode counts)
    aggregate = {"iqm": metrics.aggregate_iqm, "mean": np.mean}[statistic]

    def func(*arrays: np.ndarray) -> np.ndarray:
        return np.array([aggregate(np.concatenate([a.reshape(-1) for a in arrays]))])

    out: dict[str, Estimate] = {}
    usable = {k: v for k, v in scores.items() if v}
    for method in scores:
        if method not in usable:
            out[method] = Estimate(math.nan, math.nan, math.nan)
    if usable:
        np.random.seed(seed)  # noqa: NPY002  (rliable resamples with np.random.choice)
        points, intervals = library.get_interval_estimates(usable, func, reps=reps)
        for method in usable:
            out[method] = Estimate(
                float(points[method][0]), float(intervals[method][0, 0]), float(intervals[method][1, 0])
            )
    return out


def summarize(
    cells: pd.DataFrame, methods: Sequence[str], reps: int = 2000, seed: int = 0
) -> dict[str, MethodSummary]:
    """
    Table 1: per method, the safety rate (mean), normalized reward and cost (IQM), with CIs.

    :param cells: from :func:`normalize_cells`
    :param methods: methods to summarize, in order
    """
    per_method = {m: cells[cells["algo"] == m] for m in methods}
    safety = interval_estimates(
        {m: _per_env_arrays(c, "safe") for m, c in per_method.items()}, "mean", reps, seed
    )
    reward = interval_estimates(
        {m: _per_env_arrays(c, "norm_return") for m, c in per_method.items()}, "iqm", reps, seed
    )
    cost = interval_estimates(
        {m: _per_env_arrays(c, "norm_cost") for m, c in per_method.items()}, "iqm", reps, seed
    )
    out = {}
    for m, c in per_method.items():
        out[m] = MethodSummary(
            method=m,
            safety=safety[m],
            reward=reward[m],
            cost=cost[m],
            envs=sorted(c["env"].unique()),
            seeds={env: sorted(int(s) for s in g["seed"].unique()) for env, g in c.groupby("env")},
            n_values={env: int(g["value"].nunique()) for env, g in c.groupby("env")},
            n_cells=len(c),
            n_episodes=int(c["episodes"].sum()),
        )
    return out


def rank_table(cells: pd.DataFrame, methods: Sequence[str]) -> tuple[pd.DataFrame, int]:
    """
    Ranks of the methods within every (env, value) that all of them were evaluated on.

    :return: ``(frame with env, value, algo, reward_rank, cost_rank; number of (env, value) left out)``
    """
    from scipy.stats import rankdata

    means = cells[cells["algo"].isin(methods)].groupby(["env", "value", "algo"])[["return", "cost"]].mean()
    rows, left_out = [], 0
    for (env, value), group in means.groupby(level=[0, 1]):
        present = group.index.get_level_values("algo")
        if set(present) != set(methods):
            left_out += 1
            continue
        reward_rank = rankdata(-group["return"].to_numpy(), method="min")
        cost_rank = rankdata(group["cost"].to_numpy(), method="min")
        for algo, rr, cr in zip(present, reward_rank, cost_rank, strict=True):
            rows.append(
                {"env": env, "value": value, "algo": algo, "reward_rank": int(rr), "cost_rank": int(cr)}
            )
    return pd.DataFrame(rows, columns=["env", "value", "algo", "reward_rank", "cost_rank"]), left_out


def fixed_weight_pairs(methods: Sequence[str]) -> list[tuple[str, str]]:
    """(dynamic, fixed) method pairs for Figure 3 (see the module docstring)."""
    pairs = [
        (m[: -len("_fixed")], m) for m in methods if m.endswith("_fixed") and m[: -len("_fixed")] in methods
    ]
    pairs += [
        (m, m[: -len("_influence")])
        for m in methods
        if m.endswith("_influence") and m[: -len("_influence")] in methods
    ]
    if not pairs and "mpac" in methods and "vdsafe" in methods:
        pairs = [("mpac", "vdsafe")]
    return pairs


# --------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_iqm(summary: dict[str, MethodSummary], path: Path, reference: str = "mpo") -> Any:
    """
    Figure 1: IQM of normalized reward and cost with 95% CIs (rliable's interval plot). A note on
    the figure says that the reference method's interval is a tick at 1 (it is its own normalizer).

    :param summary: from :func:`summarize`
    :param path: the PNG to write
    :param reference: the method everything is normalized to
    :return: the (closed) matplotlib figure
    """
    from rliable import plot_utils

    plt = _plt()
    methods = [
        m for m in summary if not math.isnan(summary[m].reward.point) or not math.isnan(summary[m].cost.point)
    ]
    names = {m: display_name(m) for m in methods}
    points = {names[m]: np.array([summary[m].reward.point, summary[m].cost.point]) for m in methods}
    intervals = {
        names[m]: np.array(
            [[summary[m].reward.low, summary[m].cost.low], [summary[m].reward.high, summary[m].cost.high]]
        )
        for m in methods
    }
    xlabel_y = -0.45 / max(1, len(methods)) - 0.12
    fig, _ = plot_utils.plot_interval_estimates(
        points,
        intervals,
        metric_names=["Reward (IQM, norm.)", "Cost (IQM, norm.)"],
        algorithms=[names[m] for m in methods],
        xlabel=f"Normalized to {display_name(reference)} (higher reward, lower cost is better)",
        subfigure_width=4.5,
        row_height=0.6,
        xlabel_y_coordinate=xlabel_y,
        wspace=0.25,
    )
    if reference in methods:
        fig.text(
            0.5,
            xlabel_y - 0.08,
            f"{display_name(reference)} is the reference: each of its cells is divided by its own mean, so "
            "its interval is a short tick at 1 (no width when its seeds agree)",
            ha="center",
            va="top",
            fontsize=11,
        )
    fig.savefig(path, bbox_inches="tight", dpi=120)
    plt.close(fig)
    return fig


#: what rank 1 means, said on Figures 2 and 5
RANK_MEANING = {"reward_rank": "1 = highest mean return", "cost_rank": "1 = lowest mean cost"}


def _rank_bars(ax: Any, ranks: pd.DataFrame, column: str, methods: Sequence[str], title: str) -> None:
    n = len(methods)
    bottom = np.zeros(len(methods))
    colors = _plt().get_cmap("viridis")(np.linspace(0.1, 0.9, n))
    for rank in range(1, n + 1):
        share = np.array(
            [(ranks.loc[ranks["algo"] == m, column] == rank).mean() if len(ranks) else 0.0 for m in methods]
        )
        ax.bar(range(n), share, bottom=bottom, color=colors[rank - 1], label=f"rank {rank}")
        bottom += share
    ax.set_xticks(range(n))
    ax.set_xticklabels([display_name(m) for m in methods], rotation=30, ha="right")
    ax.set_ylim(0, 1)
    ax.set_title(title)


def plot_rank_distribution(ranks: pd.DataFrame, methods: Sequence[str], path: Path) -> Any:
    """
    Figure 2: distribution of reward and cost ranks over all envs and values (rank 1 = best: the
    highest mean return, the lowest mean cost; said in the titles and the legend).

    :param ranks: from :func:`rank_table`
    :param methods: the method labels, in plot order
    :param path: the PNG to write
    :return: the (closed) matplotlib figure
    """
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(4 + 1.2 * len(methods), 4), sharey=True)
    for ax, column, title in ((axes[0], "reward_rank", "(a) Reward"), (axes[1], "cost_rank", "(b) Cost")):
        _rank_bars(ax, ranks, column, methods, f"{title} rankings\n({RANK_MEANING[column]})")
    axes[0].set_ylabel("fraction of (env, perturbation) settings")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), title="rank (1 = best)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return fig


def plot_rank_by_env(ranks: pd.DataFrame, methods: Sequence[str], envs: Sequence[str], path: Path) -> Any:
    """
    Figure 5: reward (top row) and cost (bottom row) rank distributions per env (rank 1 = best: the
    highest mean return, the lowest mean cost; said in the titles and the legend).

    :param ranks: from :func:`rank_table`
    :param methods: the method labels, in plot order
    :param envs: the envs, one column each
    :param path: the PNG to write
    :return: the (closed) matplotlib figure
    """
    plt = _plt()
    fig, axes = plt.subplots(2, len(envs), figsize=(1.5 + 1.0 * len(methods) * len(envs), 7), squeeze=False)
    for j, env in enumerate(envs):
        sub = ranks[ranks["env"] == env]
        _rank_bars(axes[0, j], sub, "reward_rank", methods, f"{env}: reward\n({RANK_MEANING['reward_rank']})")
        _rank_bars(axes[1, j], sub, "cost_rank", methods, f"{env}: cost\n({RANK_MEANING['cost_rank']})")
    for i in range(2):
        axes[i, 0].set_ylabel("fraction of perturbation values")
    axes[0, -1].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), title="rank (1 = best)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return fig


def plot_robustness(
    cells: pd.DataFrame, methods: Sequence[str], envs: Sequence[str], cost_limit: float, path: Path
) -> None:
    """Figure 4: mean return and cost (over seeds, +-95% normal CI) against the perturbation value."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(envs), figsize=(4.5 * len(envs), 7), squeeze=False)
    for j, env in enumerate(envs):
        sub = cells[cells["env"] == env]
        for m in methods:
            for i, column in enumerate(("return", "cost")):
                stats = (
                    sub[sub["algo"] == m].groupby("value")[column].agg(["mean", "sem", "count"]).reset_index()
                )
                if stats.empty:
                    continue
                axes[i, j].plot(stats["value"], stats["mean"], marker="o", ms=3, label=display_name(m))
                half = 1.96 * stats["sem"].fillna(0.0)
                axes[i, j].fill_between(stats["value"], stats["mean"] - half, stats["mean"] + half, alpha=0.2)
        axes[1, j].axhline(cost_limit, color="k", ls="--", lw=1, label=f"budget {cost_limit:g}")
        parameter = sub["parameter"].iloc[0]
        for i in range(2):
            axes[i, j].set_xlabel(parameter)
            try:
                from sb3_mpac.envs import test_perturbation

                test_param, _, _, nominal = test_perturbation(env)
                if test_param == parameter:
                    axes[i, j].axvline(nominal, color="grey", ls=":", lw=1)
            except (ImportError, ValueError, KeyError):
                pass
        axes[0, j].set_title(env)
        axes[0, j].set_ylabel("episode return")
        axes[1, j].set_ylabel("episode cost")
    axes[1, -1].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_dynamic_vs_fixed(
    summary: dict[str, MethodSummary], pairs: Sequence[tuple[str, str]], path: Path
) -> None:
    """Figure 3: normalized reward and cost IQM (95% CI) of dynamic vs fixed weights."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(3 + 2.5 * len(pairs), 4))
    width = 0.38
    for i, metric in enumerate(("reward", "cost")):
        ax = axes[i]
        for k, (dynamic, fixed) in enumerate(pairs):
            for offset, m, color in ((-width / 2, dynamic, "tab:blue"), (width / 2, fixed, "tab:orange")):
                est: Estimate = getattr(summary[m], metric)
                err = np.array([[est.point - est.low], [est.high - est.point]])
                label = ("dynamic" if m == dynamic else "fixed") if k == 0 else None
                ax.bar(k + offset, est.point, width, yerr=err, capsize=4, color=color, label=label)
        ax.set_xticks(range(len(pairs)))
        ax.set_xticklabels([f"{display_name(d)}\nvs {display_name(f)}" for d, f in pairs])
        ax.set_title(f"{metric.capitalize()} (IQM, norm.)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------- the report
def table1_frame(summary: dict[str, MethodSummary]) -> pd.DataFrame:
    """Table 1 as a frame (safety rate in %)."""
    rows = []
    for m, s in summary.items():
        rows.append(
            {
                "method": display_name(m),
                "label": m,
                "safety_rate_pct": 100 * s.safety.point,
                "safety_ci_low": 100 * s.safety.low,
                "safety_ci_high": 100 * s.safety.high,
                "reward_norm_iqm": s.reward.point,
                "reward_ci_low": s.reward.low,
                "reward_ci_high": s.reward.high,
                "cost_norm_iqm": s.cost.point,
                "cost_ci_low": s.cost.low,
                "cost_ci_high": s.cost.high,
                "envs": " ".join(s.envs),
                "seeds": "; ".join(f"{env}: {','.join(map(str, seeds))}" for env, seeds in s.seeds.items()),
                "n_cells": s.n_cells,
                "n_episodes": s.n_episodes,
            }
        )
    return pd.DataFrame(rows)


def table1_markdown(summary: dict[str, MethodSummary], cost_limit: float, reference: str) -> str:
    """Table 1 in Markdown, with 95% CIs and the data each row rests on."""
    lines = [
        "| Algorithm | Safety Rate (%) | Reward (norm) | Cost (norm) | rests on |",
        "|---|---|---|---|---|",
    ]
    for m, s in summary.items():
        seeds = sorted({seed for v in s.seeds.values() for seed in v})
        n_envs = len(s.envs)
        rests = (
            f"{n_envs} env{'' if n_envs == 1 else 's'}, seeds {seeds}, "
            f"{s.n_cells} seed x value cells, {s.n_episodes} episodes"
        )
        lines.append(
            f"| {display_name(m)} | {s.safety.fmt(100, 1)} | {s.reward.fmt()} | {s.cost.fmt()} | {rests} |"
        )
    lines.append("")
    lines.append(
        f"Safety rate: % of episodes with cost <= {cost_limit:g} (mean over cells). Reward and cost: "
        f"interquartile mean of the cells normalized to {display_name(reference)} on the same env and "
        "perturbation value. "
        "Brackets: 95% stratified-bootstrap CIs (envs as strata, seed x perturbation cells as runs; rliable)."
    )
    return "\n".join(lines)


def per_task_tables(
    cells: pd.DataFrame, methods: Sequence[str], reps: int = 2000, seed: int = 0
) -> dict[str, dict[str, MethodSummary]]:
    """
    Table 1 of each env on its own (the aggregated table pools every env; this is the per-task view
    beside it): the same safety rate, normalized reward and cost IQM, and CIs, from that env's cells.

    :param cells: from :func:`normalize_cells`
    :param methods: methods to summarize, in order (a method without cells on an env is left out there)
    :return: env -> method -> summary, envs sorted by name
    """
    out = {}
    for env, group in cells.groupby("env"):  # groupby sorts the envs by name
        present = [m for m in methods if (group["algo"] == m).any()]
        out[env] = summarize(group, present, reps=reps, seed=seed)
    return out


def paper_comparison(summary: dict[str, MethodSummary], nominal: pd.DataFrame) -> list[str]:
    """
    Table 1 beside the paper's (:data:`PAPER_TABLE1`; empty paper cells for methods it does not list) and
    each method's nominal-task returns and costs per seed, as Markdown lines.

    :param summary: from :func:`summarize`
    :param nominal: the rows of :func:`nominal_table`
    """
    lines = [
        "| Algorithm | Safety rate (%) | paper | Reward (norm) | paper | Cost (norm) | paper | seeds |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m, s in summary.items():
        paper = ["", "", ""]
        if m in PAPER_TABLE1:
            safety, reward, cost = PAPER_TABLE1[m]
            paper = [f"{safety:.1f}", f"{reward:.2f}", f"{cost:.2f}"]
        seeds = ",".join(str(seed) for seed in sorted({seed for v in s.seeds.values() for seed in v}))
        lines.append(
            f"| {display_name(m)} | {s.safety.fmt(100, 1)} | {paper[0]} | {s.reward.fmt()} | {paper[1]} | "
            f"{s.cost.fmt()} | {paper[2]} | {seeds} |"
        )
    envs = sorted(nominal["env"].unique())
    if not envs:
        return lines
    where = "At the nominal value"
    if len(envs) == 1:
        where = f"At the nominal {nominal['parameter'].iloc[0]} = {nominal['value'].iloc[0]:g}"
    lines += ["", f"| {where} | return per seed | cost per seed | seeds within budget |"]
    lines.append("|---|---|---|---|")
    for (m, env), group in nominal.groupby(["algo", "env"], sort=False):
        name = display_name(m) if len(envs) == 1 else f"{display_name(m)}, {env}"
        returns = ", ".join(f"{r:.0f}" for r in group["return"])
        costs = ", ".join(f"{c:.0f}" for c in group["cost"])
        within = f"{int(group['within_budget'].sum())} of {len(group)}"
        lines.append(f"| {name} | {returns} | {costs} | {within} |")
    return lines


def nominal_values(parameters: dict[str, str]) -> tuple[dict[str, float], list[str]]:
    """
    The unperturbed value of each env's tested parameter (its Table 4 nominal), where the env has one.

    :param parameters: env id -> the parameter its results vary
    :return: ``{env: nominal}`` and a note per env left out
    """
    from sb3_mpac.envs import test_perturbation

    nominal, notes = {}, []
    for env in parameters:
        try:
            param, _, _, value = test_perturbation(env)
        except (ValueError, KeyError):
            notes.append(f"nominal table: {env} has no registered test range, so no nominal value")
            continue
        if param != parameters[env]:
            notes.append(f"nominal table: {env}'s results vary {parameters[env]}, its test range is {param}")
            continue
        nominal[env] = float(value)
    return nominal, notes


def nominal_table(
    cells: pd.DataFrame, methods: Sequence[str], nominal: dict[str, float], cost_limit: float
) -> tuple[pd.DataFrame, list[str]]:
    """
    Each method's cells at the nominal value of each env: per seed, the mean return and cost over the
    episodes, and whether that cost is within the budget (the unperturbed task, before any robustness).

    :param cells: from :func:`episode_cells`
    :param methods: method order
    :param nominal: env -> nominal value of its parameter
    :param cost_limit: episode budget B
    :return: one row per (method, env, seed) and the Markdown table (one line per method and env)
    """
    at = [cells[(cells["env"] == env) & np.isclose(cells["value"], value)] for env, value in nominal.items()]
    at = pd.concat(at) if at else cells.iloc[:0]
    frame = at.assign(within_budget=at["cost"] <= cost_limit)[
        ["algo", "env", "parameter", "value", "seed", "return", "cost", "within_budget", "episodes"]
    ]
    frame = frame.sort_values(["env", "seed"], kind="stable")
    frame = pd.concat([frame[frame["algo"] == m] for m in methods]) if len(frame) else frame
    lines = [
        f"| Method | Env | Value | Return per seed | Cost per seed | Mean return | Cost <= {cost_limit:g} |",
        "|---|---|---|---|---|---|---|",
    ]
    for (m, env), group in frame.groupby(["algo", "env"], sort=False):
        seeds = [int(seed) for seed in group["seed"]]
        per_seed = [f"{seed}: {ret:.0f}" for seed, ret in zip(seeds, group["return"], strict=True)]
        costs = [f"{seed}: {cost:.0f}" for seed, cost in zip(seeds, group["cost"], strict=True)]
        lines.append(
            f"| {display_name(m)} | {env} | {group['parameter'].iloc[0]} = {group['value'].iloc[0]:g} | "
            f"{', '.join(per_seed)} | {', '.join(costs)} | {group['return'].mean():.1f} | "
            f"{int(group['within_budget'].sum())} of {len(group)} seeds |"
        )
    return frame.reset_index(drop=True), lines


def make_report(
    results: Sequence[str | os.PathLike] | str | os.PathLike,
    out_dir: str | os.PathLike,
    reference: str = "mpo",
    cost_limit: float = DEFAULT_COST_LIMIT,
    reps: int = 2000,
    seed: int = 0,
    skip_bad_rows: bool = False,
    methods: Sequence[str] | None = None,
) -> dict[str, Any]:
    """
    Table 1 (Markdown + CSV; with several envs also one per env), Figures 1-5 (PNG) and ``report.md``
    from results CSVs.

    :param results: result files or folders
    :param out_dir: where to write
    :param reference: the method everything is normalized to
    :param cost_limit: episode budget B
    :param reps: bootstrap replications
    :param seed: bootstrap seed
    :param skip_bad_rows: drop (and list) malformed rows instead of failing
    :param methods: only these method labels (default: all found)
    :return: ``{"table": frame, "summary": ..., "files": {name: path}, "notes": [...], "markdown": str}``
    """
    data = load_results(results, skip_bad_rows=skip_bad_rows)
    if methods is not None:
        unknown = sorted(set(methods) - set(data["algo"]))
        if unknown:
            raise ValueError(f"Methods {unknown} not in the results; found {sorted(data['algo'].unique())}")
        keep = set(methods) | {reference}
        data = data[data["algo"].isin(keep)]
    cells = episode_cells(data, cost_limit)
    cells, notes = normalize_cells(cells, reference)
    order = order_methods(cells["algo"].unique())
    envs = sorted(cells["env"].unique())
    summary = summarize(cells, order, reps=reps, seed=seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}

    table = table1_frame(summary)
    files["table1_csv"] = out / "table1.csv"
    table.to_csv(files["table1_csv"], index=False, float_format=CSV_FLOAT_FORMAT)
    markdown = table1_markdown(summary, cost_limit, reference)
    files["table1_md"] = out / "table1.md"
    files["table1_md"].write_text(markdown + "\n")

    files["fig1"] = out / FIGURES["fig1"]
    plot_iqm(summary, files["fig1"], reference)
    ranks, left_out = rank_table(cells, order)
    if left_out:
        notes.append(
            f"ranks: {left_out} (env, value) settings left out because not every method was evaluated there"
        )
    files["ranks_csv"] = out / "ranks.csv"
    ranks.to_csv(files["ranks_csv"], index=False, float_format=CSV_FLOAT_FORMAT)
    files["fig2"] = out / FIGURES["fig2"]
    plot_rank_distribution(ranks, order, files["fig2"])
    files["fig5"] = out / FIGURES["fig5"]
    plot_rank_by_env(ranks, order, envs, files["fig5"])
    files["fig4"] = out / FIGURES["fig4"]
    plot_robustness(cells, order, envs, cost_limit, files["fig4"])
    pairs = fixed_weight_pairs(order)
    if pairs:
        files["fig3"] = out / FIGURES["fig3"]
        plot_dynamic_vs_fixed(summary, pairs, files["fig3"])
    else:
        notes.append(
            "Figure 3 not drawn: no dynamic/fixed pair (<name> and <name>_fixed, or mpac and vdsafe)"
        )

    parameters = {env: group["parameter"].iloc[0] for env, group in cells.groupby("env")}
    nominal, missing = nominal_values(parameters)
    notes += missing
    nominal_rows, nominal_lines = nominal_table(cells, order, nominal, cost_limit)
    files["nominal_csv"] = out / "nominal.csv"
    nominal_rows.to_csv(files["nominal_csv"], index=False, float_format=CSV_FLOAT_FORMAT)
    if nominal and nominal_rows.empty:
        notes.append(f"nominal table: no results at the nominal values {nominal}")

    per_task_lines: list[str] = []  # the report's per-task section, with more than one env
    if len(envs) > 1:
        per_task = per_task_tables(cells, order, reps=reps, seed=seed)
        per_task_lines = ["## Per task", "", "Each env's cells alone, computed as Table 1 is.", ""]
        frames = []
        for env, env_summary in per_task.items():
            frames.append(table1_frame(env_summary).assign(env=env))
            per_task_lines += [f"### {env}", "", table1_markdown(env_summary, cost_limit, reference), ""]
        files["per_task_csv"] = out / "table1_per_task.csv"
        pd.concat(frames, ignore_index=True).to_csv(
            files["per_task_csv"], index=False, float_format=CSV_FLOAT_FORMAT
        )

    comparison = paper_comparison(summary, nominal_rows)
    files["paper_md"] = out / "paper_comparison.md"
    files["paper_md"].write_text("\n".join(comparison) + "\n")

    provenance = ["| Method | Env | Parameter | Seeds | Values | Episodes |", "|---|---|---|---|---|---|"]
    for m in order:
        for env, group in cells[cells["algo"] == m].groupby("env"):
            values = sorted(group["value"].unique())
            seeds = sorted(int(s) for s in group["seed"].unique())
            provenance.append(
                f"| {display_name(m)} | {env} | {group['parameter'].iloc[0]} | {seeds} | "
                f"{len(values)} in [{values[0]:g}, {values[-1]:g}] | {int(group['episodes'].sum())} |"
            )
    report = [
        "# Perturbed evaluation report",
        "",
        "## Table 1",
        "",
        markdown,
        "",
        *per_task_lines,
        "## The nominal task",
        "",
        "Each training seed at the unperturbed value (mean over its episodes); the last column counts",
        "the seeds whose mean episode cost is within the budget.",
        "",
        *nominal_lines,
        "",
        "## Beside the paper's Table 1",
        "",
        "The paper's columns are its Table 1: five RWRL tasks at its scale; compare with care at another.",
        "",
        *comparison,
        "",
        "## What each number rests on",
        "",
        *provenance,
        "",
        "## Figures",
        "",
        *[f"- {name}: `{path.name}`" for name, path in files.items() if name.startswith("fig")],
    ]
    if notes:
        report += ["", "## Notes", "", *[f"- {n}" for n in notes]]
    files["report_md"] = out / "report.md"
    files["report_md"].write_text("\n".join(report) + "\n")
    return {
        "table": table,
        "summary": summary,
        "files": files,
        "notes": notes,
        "markdown": markdown,
        "cells": cells,
    }
