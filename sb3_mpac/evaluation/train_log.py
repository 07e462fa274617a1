"""Training diagnostics of a protocol's jobs, read back from the tables SB3's logger printed.

What a learning curve does not show (was the safety switch in its cost mode, where did the influence
weights sit, how large was the Lagrange multiplier) is in the ``train/...`` and ``rollout/...`` keys the
algorithm logs. A protocol job prints them as SB3's ``stdout`` tables into its job log
(``<logs>/job_logs/<job>.log``), which stays out of git with the rest of the run folder. This module
parses those tables back into a small long-format table (``training_diagnostics.csv``: one row per
job, dump and key) and draws the safety switch's cost-mode fraction (``training_diagnostics.png``),
so that statements about how a method trained can be checked from committed files.

The values are what the table printed: SB3 prints a float to 3 significant digits (an int in full).
A ``train/`` value is the mean over the gradient steps of the last ``train()`` call before the dump.
Only a finished job's log is read (its :meth:`~sb3_mpac.protocol.ProtocolJob.finished_line` is in it),
and of its attempts the last one that trained (a retry that kept an earlier model trains nothing).
"""

from __future__ import annotations

import fnmatch
import math
import re
from pathlib import Path

import pandas as pd

from sb3_mpac.evaluation.curves import method_panels, save_with_legend
from sb3_mpac.evaluation.report import CSV_FLOAT_FORMAT, display_name, order_methods
from sb3_mpac.protocol import JOB_LOG_START, RESUME_LINE, ProtocolJob

DIAGNOSTIC_COLUMNS = ("label", "env", "seed", "timesteps", "key", "value")
#: the keys kept (shell patterns): the safety switch and multiplier, the weights, the cost, the policy
DIAGNOSTIC_KEYS = (
    "rollout/ep_rew_mean",
    "rollout/ep_cost_mean",
    "train/cost_mode_fraction",
    "train/lagrange_multiplier",
    "train/cost_estimate",
    "train/cost_budget",
    "train/phi_*",
    "train/policy_std",
    "train/temperature",
)


class NoTrainingTables(ValueError):
    """A job log that is not a finished job's, or whose attempts printed no training table (verbose 0)."""


def parse_sb3_tables(text: str) -> list[dict[str, float]]:
    """
    The key/value tables of SB3's ``stdout`` logger output (``HumanOutputFormat``) in ``text``.

    A table is the block between two dashed lines; ``| section/ |  |`` rows give the prefix of the
    indented ``|    name | value |`` rows under them. Rows whose value is not a number, and keys SB3
    truncated (ending in ``...``), are skipped.

    :param text: the captured output
    :return: one ``{"section/name": value}`` dict per table, in the order printed
    """
    tables: list[dict[str, float]] = []
    current: dict[str, float] | None = None
    section = ""
    for line in text.splitlines():
        stripped = line.strip()
        if stripped and set(stripped) == {"-"}:  # a dashed border: opens or closes a table
            if current:
                tables.append(current)
            current, section = {}, ""
            continue
        if current is None or not (stripped.startswith("|") and stripped.endswith("|")):
            if current:  # anything else ends the table (a closing border went missing)
                tables.append(current)
            current = None
            continue
        cells = stripped[1:-1].split("|")
        if len(cells) != 2:
            continue
        indented = cells[0].startswith("    ")  # "| " + SB3's 3-space indent of the keys under a tag
        name, value = cells[0].strip(), cells[1].strip()
        if name.endswith("/") and not value:
            section = name
            continue
        if name.endswith("..."):  # SB3 cut a key longer than its max_length: not the key's name
            continue
        try:
            number = float(value)
        except ValueError:
            continue
        current[(section if indented else "") + name] = number
    if current:
        tables.append(current)
    return tables


#: the first line of a training resumed from its snapshot (``train.py --resume``), with the step
_RESUMED = re.compile(re.escape(RESUME_LINE.split("{step}")[0]) + r"(\d+)")


def _step_tables(attempt: str) -> list[dict[str, float]]:
    """The logger tables of one attempt's output that have a ``time/total_timesteps``."""
    return [t for t in parse_sb3_tables(attempt) if math.isfinite(t.get("time/total_timesteps", math.nan))]


def job_diagnostics(
    job: ProtocolJob, log: str | Path, keys: tuple[str, ...] = DIAGNOSTIC_KEYS
) -> pd.DataFrame:
    """
    One finished job's diagnostics from its job log: the kept keys of every table (with a
    ``time/total_timesteps``) of the last attempt that printed a ``train/`` key and, where that attempt
    resumed from a snapshot, of the attempts it continued, up to the snapshot's step.

    :param job: the protocol job
    :param log: its job log (:meth:`~sb3_mpac.protocol.ProtocolJob.log_path`)
    :param keys: shell patterns of the keys to keep
    :return: rows of :data:`DIAGNOSTIC_COLUMNS`, ``timesteps`` from the table's ``time/total_timesteps``
    :raises FileNotFoundError: no such log
    :raises NoTrainingTables: the log does not say the job finished, or no attempt printed a training
        table
    """
    text = Path(log).read_text(errors="replace")
    if not job.log_says_finished(text):
        raise NoTrainingTables(f"{job.name}: {log} is not a finished job's log")
    attempts = text.split(JOB_LOG_START)[1:] or [text]  # the output after each attempt's start line
    for i in reversed(range(len(attempts))):
        tables = _step_tables(attempts[i])
        if any(key.startswith("train/") for table in tables for key in table):
            break
    else:
        raise NoTrainingTables(f"{job.name}: no attempt in {log} printed a training table")
    # an attempt that resumed from a snapshot goes on from the attempt before it, at the snapshot's step
    # (what that attempt printed after its snapshot, before it was killed, is left out)
    while i > 0 and (resumed := _RESUMED.search(attempts[i])):
        step = int(resumed.group(1))
        i -= 1
        while i > 0 and not _step_tables(attempts[i]):  # it died before a table (e.g. while resuming)
            i -= 1
        tables = [t for t in _step_tables(attempts[i]) if t["time/total_timesteps"] <= step] + tables
    rows = [
        (job.label, job.env_id, job.seed, int(table["time/total_timesteps"]), key, value)
        for table in tables
        for key, value in table.items()
        if any(fnmatch.fnmatchcase(key, pattern) for pattern in keys) and math.isfinite(value)
    ]
    return pd.DataFrame(rows, columns=list(DIAGNOSTIC_COLUMNS))


def write_diagnostics_csv(diagnostics: pd.DataFrame, path: str | Path) -> None:
    """
    ``training_diagnostics.csv`` with the report's float format, sorted by job, steps and key.

    :param diagnostics: rows of :func:`job_diagnostics`
    :param path: the CSV
    """
    ordered = diagnostics.sort_values(["label", "env", "seed", "timesteps", "key"], kind="stable")
    ordered.to_csv(path, index=False, float_format=CSV_FLOAT_FORMAT)


def plot_cost_mode(diagnostics: pd.DataFrame, path: str | Path, columns: int = 5) -> bool:
    """
    The safety switch's cost-mode fraction against the training steps: one panel per method that
    logs it (the paper's order), one line per seed; one env per figure (the first one's).

    :param diagnostics: rows of :func:`job_diagnostics`
    :param path: the PNG
    :param columns: panels per row
    :return: whether a figure was written (False: no job logs ``train/cost_mode_fraction``)
    """
    sub = diagnostics[diagnostics["key"] == "train/cost_mode_fraction"]
    if sub.empty:
        return False
    sub = sub[sub["env"] == sorted(sub["env"].unique())[0]]
    methods = order_methods(sub["label"].unique())
    seeds = sorted(sub["seed"].unique())
    plt, fig, panels = method_panels(methods, rows_per_method=1, panel_height=2.4, columns=columns)
    handles = {}
    for i, (m, (ax,)) in enumerate(zip(methods, panels, strict=True)):
        for k, seed in enumerate(seeds):
            run = sub[(sub["label"] == m) & (sub["seed"] == seed)].sort_values("timesteps")
            if not run.empty:
                (handles[seed],) = ax.plot(
                    run["timesteps"] / 1000, run["value"], marker="o", ms=2.5, lw=1, color=f"C{k % 10}"
                )
        ax.set_title(display_name(m), fontsize=9)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("training steps (k)", fontsize=8)
        if i % min(len(methods), columns) == 0:
            ax.set_ylabel("cost-mode fraction")
    env = sub["env"].iloc[0]
    title = f"{env}: share of the updates in the safety switch's cost mode (train/cost_mode_fraction)"
    seeds_drawn = sorted(handles)
    legend = [handles[s] for s in seeds_drawn], [f"seed {s}" for s in seeds_drawn]
    save_with_legend(plt, fig, *legend, title, path)
    return True
