"""Collect the training-time evaluations of a protocol's finished jobs into the results folder.

Example::

    python scripts/training_curves.py protocols/cpu_cartpole.yml -o results/cpu_cartpole

For every finished job (its episode CSV is in ``<out>/episodes/``) this reads the ``evaluations.npz``
of its Zoo run under ``-f/--log-folder`` (default ``logs/reproduce/<protocol name>``, as
``reproduce.py``) and writes ``<out>/training_curves.csv`` (label, env, seed, timesteps, mean return
and cost of the evaluation episodes) and ``<out>/training_curves.png`` (return and cost against the
training steps, one panel per method, one line per seed). Rows already in ``training_curves.csv`` for
jobs whose run folder is not on this machine (results continued on another one) are kept, not lost;
a finished job with neither is listed, and written to ``<out>/training_curves_missing.csv`` (label, env,
seed; the file is removed when every finished job has its rows). ``reproduce.py`` runs this script as
each job finishes, so the rows are there before the run folder can be lost. See
:mod:`sb3_mpac.evaluation.curves`.

From the same jobs' logs (``<log folder>/job_logs/<job>.log``, the SB3 tables their training printed) it
writes ``<out>/training_diagnostics.csv`` (label, env, seed, timesteps, key, value for the keys in
:data:`~sb3_mpac.evaluation.train_log.DIAGNOSTIC_KEYS`: the safety switch's cost-mode fraction, the
Lagrange multiplier, the influence weights phi, the cost estimate, the policy's std ...) and
``<out>/training_diagnostics.png`` (the cost-mode fraction per method), with the same rule for jobs
whose log is elsewhere. See :mod:`sb3_mpac.evaluation.train_log`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from sb3_mpac.evaluation.curves import CURVE_COLUMNS, job_evaluations, plot_training_curves, write_curves_csv
from sb3_mpac.evaluation.train_log import (
    DIAGNOSTIC_COLUMNS,
    NoTrainingTables,
    job_diagnostics,
    plot_cost_mode,
    write_diagnostics_csv,
)
from sb3_mpac.protocol import ProtocolJob, load_protocol

CSV_NAME, PNG_NAME = "training_curves.csv", "training_curves.png"
DIAGNOSTICS_CSV, DIAGNOSTICS_PNG = "training_diagnostics.csv", "training_diagnostics.png"
MISSING_CSV, MISSING_COLUMNS = "training_curves_missing.csv", ("label", "env", "seed")


def build_parser() -> argparse.ArgumentParser:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("protocol", help="the protocol file (protocols/*.yml)")
    parser.add_argument("-o", "--out", default=None, help="results folder (default: results/<protocol name>)")
    parser.add_argument(
        "-f",
        "--log-folder",
        default=None,
        help="the jobs' log folder (default: logs/reproduce/<protocol name>)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        protocol = load_protocol(args.protocol)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out or protocol.default_out)
    logs = Path(args.log_folder or protocol.default_logs)
    finished = [job for job in protocol.jobs() if (out / "episodes" / f"{job.key}.csv").is_file()]
    if not finished:
        print(f"error: no finished job in {out / 'episodes'}", file=sys.stderr)
        return 2
    try:
        old = read_rows(out / CSV_NAME, CURVE_COLUMNS)
        curves, missing = gather(finished, lambda job: job_evaluations(job, logs / job.key), old)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not curves:
        print(f"error: no training evaluations under {logs} for the finished jobs", file=sys.stderr)
        return 2
    table = pd.concat(curves, ignore_index=True)
    write_curves_csv(table, out / CSV_NAME)
    plot_training_curves(table, out / PNG_NAME, cost_limit=protocol.evaluation["cost_limit"])
    print(f"{len(curves)} of {len(finished)} finished jobs -> {out / CSV_NAME}, {out / PNG_NAME}")
    for job in missing:
        print(f"note: {job.name}: finished, but no evaluations.npz under {logs} and no rows in {CSV_NAME}")
    write_missing(missing, out / MISSING_CSV)
    return write_diagnostics(finished, out, logs)


def write_diagnostics(finished: list[ProtocolJob], out: Path, logs: Path) -> int:
    """
    ``training_diagnostics.csv`` and ``.png`` of the finished jobs from their job logs (see the module
    docstring); nothing when no job has a log with training tables or rows in the CSV.

    :param finished: the finished jobs
    :param out: the results folder
    :param logs: the jobs' log folder
    :return: exit code (2: the CSV there has other columns; it is left as it is)
    """
    try:
        old = read_rows(out / DIAGNOSTICS_CSV, DIAGNOSTIC_COLUMNS)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    # a log of an unfinished attempt, or one trained with verbose 0, is like no log: the CSV's rows stay
    diagnostics, unlogged = gather(
        finished,
        lambda job: job_diagnostics(job, job.log_path(logs)),
        old,
        absent=(FileNotFoundError, NoTrainingTables),
    )
    if diagnostics:
        table = pd.concat(diagnostics, ignore_index=True)
        write_diagnostics_csv(table, out / DIAGNOSTICS_CSV)
        drawn = plot_cost_mode(table, out / DIAGNOSTICS_PNG)
        if not drawn:  # no job logs a cost mode: a figure of an earlier run would be stale
            (out / DIAGNOSTICS_PNG).unlink(missing_ok=True)
        print(f"{len(diagnostics)} of {len(finished)} finished jobs -> {out / DIAGNOSTICS_CSV}", end="")
        print(f", {out / DIAGNOSTICS_PNG}" if drawn else " (no job logs a cost mode: no figure)")
    for job in unlogged:
        print(
            f"note: {job.name}: finished, but no finished job log with training tables under "
            f"{logs / 'job_logs'} and no rows in {DIAGNOSTICS_CSV}"
        )
    return 0


def write_missing(missing: list[ProtocolJob], path: Path) -> None:
    """
    ``training_curves_missing.csv``: the finished jobs whose training evaluations are nowhere (label, env,
    seed), so that a results folder says which curves it lacks; removed when there is none.
    """
    if not missing:
        path.unlink(missing_ok=True)
        return
    rows = pd.DataFrame([(job.label, job.env_id, job.seed) for job in missing], columns=MISSING_COLUMNS)
    rows.to_csv(path, index=False)
    print(f"{len(missing)} finished jobs without training evaluations -> {path}")


def read_rows(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    """
    The rows already in ``path`` (none when there is no such file).

    :param path: a CSV this script wrote
    :param columns: the columns it must have
    :raises ValueError: its columns are not ``columns``
    """
    if not path.is_file():
        return pd.DataFrame(columns=list(columns))
    rows = pd.read_csv(path)
    if list(rows.columns) != list(columns):
        raise ValueError(f"{path} has columns {list(rows.columns)}, expected {list(columns)}")
    return rows


def gather(
    finished: list[ProtocolJob],
    read: Callable[[ProtocolJob], pd.DataFrame],
    old: pd.DataFrame,
    absent: tuple[type[Exception], ...] = (FileNotFoundError,),
) -> tuple[list[pd.DataFrame], list[ProtocolJob]]:
    """
    ``read(job)`` of every finished job; where its source is not on this machine (``read`` raises one of
    ``absent``: the job ran on another one), the job's rows already in ``old``, so that nothing committed
    is lost.

    :param finished: the finished jobs
    :param read: a job's rows from its files here
    :param old: the rows already in the CSV
    :param absent: the exceptions of ``read`` that mean "not here"
    :return: the frames, and the jobs with neither
    """
    frames, missing = [], []
    for job in finished:
        try:
            frames.append(read(job))
        except absent:
            kept = old[(old["label"] == job.label) & (old["env"] == job.env_id) & (old["seed"] == job.seed)]
            if kept.empty:
                missing.append(job)
            else:
                frames.append(kept)
    return frames, missing


if __name__ == "__main__":
    sys.exit(main())
