"""Collect the training-time evaluations of a protocol's finished jobs into the results folder.

Example::

    python scripts/training_curves.py protocols/cpu_cartpole.yml -o results/cpu_cartpole

For every finished job (its episode CSV is in ``<out>/episodes/``) this reads the ``evaluations.npz``
of its Zoo run under ``-f/--log-folder`` (default ``logs/reproduce/<protocol name>``, as
``reproduce.py``) and writes ``<out>/training_curves.csv`` (label, env, seed, timesteps, mean return
and cost of the evaluation episodes) and ``<out>/training_curves.png`` (return and cost against the
training steps, one panel per method, one line per seed). Rows already in ``training_curves.csv`` for
jobs whose run folder is not on this machine (results continued on another one) are kept, not lost;
a finished job with neither is listed. See :mod:`sb3_mpac.evaluation.curves`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from sb3_mpac.evaluation.curves import CURVE_COLUMNS, job_evaluations, plot_training_curves, write_curves_csv
from sb3_mpac.protocol import load_protocol

CSV_NAME, PNG_NAME = "training_curves.csv", "training_curves.png"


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
    old = pd.read_csv(out / CSV_NAME) if (out / CSV_NAME).is_file() else pd.DataFrame(columns=CURVE_COLUMNS)
    if list(old.columns) != list(CURVE_COLUMNS):
        print(
            f"error: {out / CSV_NAME} has columns {list(old.columns)}, expected {list(CURVE_COLUMNS)}",
            file=sys.stderr,
        )
        return 2
    frames, missing = [], []
    for job in finished:
        try:
            frames.append(job_evaluations(job, logs / job.key))
        except FileNotFoundError:
            kept = old[(old["label"] == job.label) & (old["env"] == job.env_id) & (old["seed"] == job.seed)]
            if kept.empty:
                missing.append(job.name)
            else:
                frames.append(kept)
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    if not frames:
        print(f"error: no training evaluations under {logs} for the finished jobs", file=sys.stderr)
        return 2
    curves = pd.concat(frames, ignore_index=True)
    write_curves_csv(curves, out / CSV_NAME)
    plot_training_curves(curves, out / PNG_NAME, cost_limit=protocol.evaluation["cost_limit"])
    print(f"{len(frames)} of {len(finished)} finished jobs -> {out / CSV_NAME}, {out / PNG_NAME}")
    for name in missing:
        print(f"note: {name}: finished, but no evaluations.npz under {logs} and no rows in {CSV_NAME}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
