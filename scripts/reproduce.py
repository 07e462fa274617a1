"""Run an experiment protocol end to end: train every job, evaluate it on the perturbed grid, report.

Example::

    python scripts/reproduce.py protocols/cpu_cartpole.yml -o results/cpu_cartpole
    python scripts/reproduce.py protocols/paper.yml --dry-run          # jobs + compute estimate
    python scripts/reproduce.py protocols/paper.yml --backend ray --address auto

A protocol file (``protocols/*.yml``; the format is in :mod:`sb3_mpac.protocol` and at the top of
each file) names the tasks, methods (and named variants: a base algo + hyperparameter overrides),
seeds, training steps, the hyperparameters every method shares, and the evaluation grid. The same
code runs it at every scale: ``protocols/cpu_cartpole.yml`` on a CPU, ``protocols/paper.yml`` (the
paper's Table 2 on the five RWRL tasks) on a cluster.

One job = one (method, task, seed), in one fresh Python process:

1. train through the RL Zoo path: ``scripts/train.py --algo A --env E --seed S -n N -params ...``
   into the job's own log folder ``<logs>/<label>_<env>_seed<S>/`` (a model trained by an earlier,
   interrupted run of the same job with the same settings is kept; any other leftover is removed);
2. evaluate on the grid: ``scripts/evaluate.py ... --label L`` into ``<out>/.staging/<job>/``
   (always from scratch);
3. commit: check the rows (one per grid value x episode, no duplicate), write the job's settings
   file, then move the CSV into ``<out>/episodes/`` with one atomic rename. A job is finished when
   its CSV is there, and only then.

So an interrupted run (a killed process, a lost worker) resumes at job granularity: a finished job
is never redone, an unfinished one restarts, and no episode row is lost or written twice. When every
job has finished, the rliable report (Table 1 as Markdown and CSV, Figures 1-5) is written to
``<out>/report/``, with exactly what ``python scripts/report.py <out>/episodes -o <out>/report``
writes (with the protocol's ``report`` options: ``--reps``, ``--seed``, ``--reference``,
``--cost-limit``; the command is printed).

What the results folder ``-o`` (default ``results/<protocol name>``) holds, small files only::

    protocol.yml                                   the protocol of the latest run (a copy)
    episodes/<label>_<env>_seed<S>.csv             one row per episode (evaluate.py's columns)
    episodes/<label>_<env>_seed<S>.settings.json   what the job ran with: protocol settings, the
                                                   train/evaluate commands, versions, durations
    report/                                        table1.md, table1.csv, ranks.csv, nominal.csv,
                                                   paper_comparison.md, report.md, fig*.png
    training_curves.csv, training_curves.png       the evaluations made during training (when the
                                                   protocol's eval_freq > 0; scripts/training_curves.py,
                                                   run as each job finishes and after the report)
    training_curves_missing.csv                    finished jobs whose evaluations are nowhere (their
                                                   run folder was lost before they were gathered)
    training_diagnostics.csv, .png                 what the training logged (train/cost_mode_fraction,
                                                   train/phi_*, ...), from the job logs (verbose 1)

Models, the Zoo's run folders and the job logs go to ``-f/--log-folder`` (default
``logs/reproduce/<protocol name>``; ``<logs>/job_logs/<job>.log``), which git ignores. A finished
job whose settings file disagrees with the protocol (the protocol was edited) or with the Zoo file's
entry it trained with (``zoo_hyperparams/<algo>.yml`` was edited) is refused, naming the difference,
rather than mixing results; so are CSVs in ``episodes/`` of jobs the protocol does
not have. Two runs on one results folder at a time are refused (a lock file).

``--methods LABEL ...`` and ``--seeds S ...`` run a part of the protocol (those methods' jobs on those
seeds, in the order of the labels; by default a run goes seed by seed, and jobs whose interrupted
training resumes from a snapshot go first); the report waits until every job of the protocol has
finished.

``--dry-run`` prints the jobs (and which are finished) and a compute estimate: updates per job
(from ``n_timesteps``, ``learning_starts``, ``train_freq``, ``gradient_steps``) divided by the
update speed, measured here by timing the real update of each method's configuration on each task
for ``--timing-seconds`` (or given with ``--updates-per-second``), plus the env steps (training,
the Zoo's evaluations, the grid) at the measured env speed. Once some jobs have finished, it also
estimates the jobs still to run from the durations those recorded (the median per method and task of
the training + evaluation seconds in their settings files), which count what the timing leaves out.

``--backend local`` runs ``--n-jobs`` jobs at a time as subprocesses; ``--backend ray`` makes each
job a Ray task (``num_cpus=1``) on the cluster at ``--address`` (``auto``, ``host:port``), or on a
new local Ray instance with ``--n-jobs`` CPUs when no address is given; ``--gpus-per-job`` makes
each task ask for (a share of) a GPU, for protocols that train on ``device: cuda`` / ``auto``. Ray's
workers must see the same repository and folders (a shared file system). ``pip install 'sb3_mpac[ray]'``.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import datetime
import json
import os
import pickle
import shlex
import shutil
import subprocess
import sys
import time
import traceback
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_mpac.jobs import BACKENDS, ProcessJob, init_ray, load_script, run_jobs
from sb3_mpac.protocol import JOB_LOG_START, Protocol, ProtocolJob, load_protocol

SCRIPTS = Path(__file__).resolve().parent
EPISODES, REPORT, STAGING, LOCK = "episodes", "report", ".staging", ".reproduce.lock"
TRAINED_MARKER = "trained.json"
#: written when a job's training starts: its settings, so that a snapshot of it may be resumed
STARTED_MARKER = "started.json"
#: env steps between exact snapshots of each job's training (``--snapshot-freq``)
SNAPSHOT_FREQ = 10_000
#: the packages whose versions each job's settings file records
RECORDED_PACKAGES = (
    "sb3_mpac",
    "torch",
    "numpy",
    "stable_baselines3",
    "rl_zoo3",
    "gymnasium",
    "dm_control",
    "mujoco",
)


def build_parser() -> argparse.ArgumentParser:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("protocol", help="protocol file, e.g. protocols/cpu_cartpole.yml")
    parser.add_argument("-o", "--out", default=None, help="results folder (default: results/<protocol name>)")
    parser.add_argument(
        "-f",
        "--log-folder",
        default=None,
        help="models, Zoo run folders and job logs (default: logs/reproduce/<protocol name>)",
    )
    parser.add_argument(
        "--backend", choices=BACKENDS, default="local", help="where jobs run (default: local)"
    )
    parser.add_argument(
        "--address",
        default=None,
        help="Ray cluster address (auto, host:port); default: a new local Ray instance with --n-jobs CPUs",
    )
    parser.add_argument(
        "--n-jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="jobs at a time (local backend, or the CPUs of a local Ray instance; default: cores)",
    )
    parser.add_argument(
        "--gpus-per-job",
        type=float,
        default=0.0,
        help="Ray: GPUs each job asks for (e.g. 0.25: four jobs share a GPU; default 0)",
    )
    parser.add_argument("--dry-run", action="store_true", help="print the jobs and a compute estimate only")
    parser.add_argument(
        "--updates-per-second",
        type=float,
        default=None,
        help="dry run: the update speed to assume for every method (default: measure each one here)",
    )
    parser.add_argument(
        "--steps-per-second",
        type=float,
        default=None,
        help="dry run with --updates-per-second: the env speed to assume (default: env steps not counted)",
    )
    parser.add_argument(
        "--timing-seconds",
        type=float,
        default=1.0,
        help="dry run: seconds of timed updates per method and task (default: 1)",
    )
    parser.add_argument(
        "--timing-device", default="cpu", help="dry run: torch device of the timing (default: cpu)"
    )
    parser.add_argument(
        "--methods",
        nargs="+",
        default=None,
        metavar="LABEL",
        help="run only these methods' jobs, in this order (default: every method, in the protocol's order)",
    )
    parser.add_argument(
        "--seeds", nargs="+", type=int, default=None, metavar="S", help="run only these seeds' jobs"
    )
    parser.add_argument(
        "--snapshot-freq",
        type=int,
        default=SNAPSHOT_FREQ,
        help=f"env steps between exact snapshots of each job's training, from which a killed job resumes "
        f"(same result as uninterrupted; 0: no new snapshots; default {SNAPSHOT_FREQ})",
    )
    parser.add_argument("--no-report", action="store_true", help="train and evaluate only")
    return parser


def select_jobs(
    jobs: list[ProtocolJob], methods: list[str] | None, seeds: list[int] | None
) -> list[ProtocolJob]:
    """The jobs of ``--methods`` and ``--seeds`` (each ``None``: all), in the order of ``methods``.

    :raises ValueError: a method label or seed the protocol does not have (naming the valid ones), or
        a selection with no job
    """
    labels = list(dict.fromkeys(job.label for job in jobs))
    known_seeds = sorted({job.seed for job in jobs})
    unknown = [m for m in methods or [] if m not in labels]
    if unknown:
        raise ValueError(
            f"--methods: the protocol has no method {', '.join(unknown)}; it has {', '.join(labels)}"
        )
    unknown_seeds = [s for s in seeds or [] if s not in known_seeds]
    if unknown_seeds:
        raise ValueError(
            f"--seeds: the protocol has no seed {', '.join(map(str, unknown_seeds))}; "
            f"it has {_fmt_seeds(known_seeds)}"
        )
    chosen = [
        j for j in jobs if (methods is None or j.label in methods) and (seeds is None or j.seed in seeds)
    ]
    if not chosen:
        raise ValueError(
            f"--methods {' '.join(methods or labels)} and --seeds {' '.join(map(str, seeds or known_seeds))} "
            "select no job of the protocol (a variant runs on its own seeds; --dry-run lists the jobs)"
        )
    if methods is not None:
        chosen.sort(key=lambda job: methods.index(job.label))  # stable: seeds stay in protocol order
    return chosen


# --------------------------------------------------------------------------- files of a job
@dataclass(frozen=True)
class JobFiles:
    """Where a job's files go (paths as given, relative to the working directory or absolute)."""

    csv: Path
    settings: Path
    staging: Path
    train_dir: Path
    log: Path
    #: the rows of the best feasible model (``evaluation.best_feasible``; ``None`` without it)
    selected_csv: Path | None = None
    selected_settings: Path | None = None

    @classmethod
    def of(cls, job: ProtocolJob, out: Path, logs: Path) -> JobFiles:
        selected = bool(job.evaluation.get("best_feasible"))
        return cls(
            csv=out / EPISODES / f"{job.key}.csv",
            settings=out / EPISODES / f"{job.key}.settings.json",
            staging=out / STAGING / job.key,
            train_dir=logs / job.key,
            log=job.log_path(logs),
            selected_csv=out / EPISODES / f"{job.selected_key}.csv" if selected else None,
            selected_settings=out / EPISODES / f"{job.selected_key}.settings.json" if selected else None,
        )


def _differences(then: Any, now: Any, prefix: str = "") -> list[str]:
    """The keys whose values differ between two settings dicts, as ``key: then -> now``."""
    if isinstance(then, dict) and isinstance(now, dict):
        out = []
        for key in dict.fromkeys([*then, *now]):
            out += _differences(then.get(key), now.get(key), f"{prefix}{key}.")
        return out
    return [] if then == now else [f"{prefix.rstrip('.')}: {then!r} then, {now!r} now"]


def job_status(job: ProtocolJob, files: JobFiles) -> tuple[str, str | None]:
    """
    ``("done", None)`` when the job's CSV and settings are there and match the job; ``("todo", None)``
    when its CSV is not there; ``("conflict", why)`` when a CSV is there from other settings.
    """
    if not files.csv.is_file():
        return "todo", None
    if files.selected_csv is not None and not files.selected_csv.is_file():
        return "todo", None  # evaluated again (the trained model is kept), both CSVs rewritten
    try:
        recorded = json.loads(files.settings.read_text())
        saved = recorded["job"]
    except (OSError, ValueError, KeyError, TypeError):
        return "conflict", f"{files.csv} has no readable settings file {files.settings.name}"
    differ = _differences(saved, job.settings())
    if differ:
        return "conflict", f"{files.csv} was made with other settings ({'; '.join(differ)})"
    # the Zoo file's entry the job trained with (recorded with the settings): an edit to
    # zoo_hyperparams/<algo>.yml since then changes what a rerun of the job would train
    zoo = recorded.get("zoo_hyperparams")
    differ = [] if zoo is None else _differences(zoo, job.zoo_hyperparams())
    if differ:
        where = f"zoo_hyperparams/{job.algo}.yml's {job.env_id} entry"
        return (
            "conflict",
            f"{files.csv} was made with other Zoo hyperparameters ({where}: {'; '.join(differ)})",
        )
    return "done", None


def _write_atomic(path: Path, text: str) -> None:
    """Write a file whole or not at all: a temporary file beside it, fsync, rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(partial, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(partial, path)


# --------------------------------------------------------------------------- inside a job's process
def _versions() -> dict[str, Any]:
    """
    What the numbers depend on beyond the settings: package versions, the commit (and whether the
    working tree had uncommitted changes), the CPU and the kernels torch picks for it. Floating-point
    results differ in their last bits across CPUs and library versions, and a training run amplifies
    such differences, so a single seed's curve is comparable across runs only where these agree.
    """
    from importlib.metadata import PackageNotFoundError, version

    import torch as th

    out: dict[str, Any] = {"python": sys.version.split()[0]}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    out["cpu"] = _cpu_model()
    out["torch_cpu_capability"] = th.backends.cpu.get_cpu_capability()
    out["git_commit"] = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    out["git_dirty"] = None if status is None else bool(status)
    return out


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(
            ["git", *args], cwd=SCRIPTS, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None


def _cpu_model() -> str | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or None


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _trained_model(job: ProtocolJob, files: JobFiles) -> str | None:
    """The model of an earlier run of this job with the same training settings, if one finished."""
    from sb3_mpac.evaluation.perturbed import find_trained_runs

    marker = files.train_dir / TRAINED_MARKER
    try:
        saved = json.loads(marker.read_text())
        if saved["train"] != job.train_settings():
            return None
        runs = find_trained_runs(files.train_dir, job.algo, job.env_id, [job.seed], verbose=False)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return runs[0].model_path if len(runs) == 1 else None


def _check_rows(job: ProtocolJob, path: Path, label: str | None = None) -> int:
    """
    Make sure the staged CSV holds each (value, episode) of the grid once; return the row count.

    :param label: the rows' method label (default: the job's)
    """
    from sb3_mpac.evaluation.perturbed import canonical_value

    param, values = job.grid()
    expected = {(param, canonical_value(v), k) for v in values for k in range(job.evaluation["episodes"])}
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    keys = [(r["parameter"], canonical_value(float(r["value"])), int(r["episode"])) for r in rows]
    own = (label or job.label, job.env_id, job.seed)
    wrong = [r for r in rows if (r["algo"], r["env"], int(r["seed"])) != own]
    if len(keys) != len(set(keys)) or set(keys) != expected or wrong:
        raise RuntimeError(
            f"{path}: {len(rows)} rows, {len(set(keys))} distinct episodes, {len(wrong)} of another job; "
            f"expected each of the {len(expected)} (value, episode) pairs of the grid once"
        )
    return len(rows)


def run_job_here(spec: dict[str, Any]) -> int:
    """
    The body of one job's process: train (unless a finished model of the same settings is there),
    evaluate from scratch into the staging folder, then commit the rows (see the module docstring).

    :param spec: ``{"job": ProtocolJob.to_dict(), "out": results folder, "logs": log folder}``
    :return: exit code (0: the job's CSV is in place)
    """
    job = ProtocolJob.from_dict(spec["job"])
    files = JobFiles.of(job, Path(spec["out"]), Path(spec["logs"]))
    if job_status(job, files)[0] == "done":
        print(f"[reproduce] {job.name}: finished already ({files.csv})", flush=True)
        return 0
    seconds: dict[str, float] = {}
    model = _trained_model(job, files)
    train_argv = job.train_argv(files.train_dir, snapshot_freq=spec.get("snapshot_freq", 0))
    if model is not None:
        print(f"[reproduce] {job.name}: keeping the model of an earlier run with the same settings: {model}")
    else:
        snapshot, why = _snapshot_to_resume(job, files)
        start = time.time()
        if snapshot is not None:
            from sb3_mpac.common.snapshot import read_snapshot_header

            header = read_snapshot_header(snapshot)
            print(
                f"[reproduce] {job.name}: resuming the interrupted training from its snapshot at step "
                f"{header['num_timesteps']} of {header['total_timesteps']}: {snapshot}",
                flush=True,
            )
            started = _read_json(files.train_dir / STARTED_MARKER)
            started["resumed_at"] = [*started.get("resumed_at", []), header["num_timesteps"]]
            started["resumed_versions"] = [*started.get("resumed_versions", []), _versions()]
            _write_atomic(files.train_dir / STARTED_MARKER, json.dumps(started, indent=1) + "\n")
            try:
                rc = load_script(SCRIPTS / "train.py").main(["--resume", str(snapshot)])
            except Exception:
                rc = 1
                traceback.print_exc()
            if rc:  # a snapshot that cannot be resumed is put aside: the next run starts over
                snapshot.rename(snapshot.with_name(f"{snapshot.name}.failed"))
                print(
                    f"[reproduce] {job.name}: resuming {snapshot} failed; put aside, the next run starts over"
                )
                return rc
            earlier = float(header.get("train_seconds", 0.0))
        else:
            if files.train_dir.exists():
                leftovers = f"the leftovers of an unfinished run in {files.train_dir}"
                because = f" ({why})" if why else ""
                print(f"[reproduce] {job.name}: removing {leftovers}{because}", flush=True)
                shutil.rmtree(files.train_dir)
            # what the training starts with: a snapshot resumes only under the same (see _snapshot_to_resume)
            started = {
                "train": job.train_settings(),
                "zoo_hyperparams": job.zoo_hyperparams(),
                "versions": _versions(),
            }
            _write_atomic(files.train_dir / STARTED_MARKER, json.dumps(started, indent=1) + "\n")
            rc = load_script(SCRIPTS / "train.py").main(train_argv)
            earlier = 0.0
        if rc:
            return rc
        seconds["train"] = earlier + time.time() - start
        model = _trained_model_path(job, files)
        steps = _saved_steps(model)
        if steps is None or steps < job.n_timesteps:  # e.g. Ctrl-C: train.py saves what it has, exits 0
            print(f"[reproduce] {job.name}: its training stopped at step {steps} of {job.n_timesteps}")
            return 1
        marker = {"train": job.train_settings(), "model": model, "seconds": seconds["train"]}
        marker["versions"] = started["versions"]
        if started.get("resumed_at"):
            marker["resumed_at"] = started["resumed_at"]
            marker["resumed_versions"] = started["resumed_versions"]
        _write_atomic(files.train_dir / TRAINED_MARKER, json.dumps(marker, indent=1) + "\n")
    shutil.rmtree(files.staging, ignore_errors=True)
    eval_argv = job.eval_argv(files.train_dir, files.staging)
    start = time.time()
    rc = load_script(SCRIPTS / "evaluate.py").main(eval_argv)
    if rc:
        return rc
    seconds["evaluate"] = time.time() - start
    from sb3_mpac.evaluation.perturbed import csv_path, read_settings

    staged = csv_path(files.staging, job.label, job.env_id)
    n_rows = _check_rows(job, staged)
    selected = _evaluate_selected(job, files, seconds) if files.selected_csv is not None else None
    if isinstance(selected, int):
        return selected
    settings = {
        **(read_settings(staged) or {}),  # cost_limit, eval_seed, max_episode_steps: what report.py checks
        "job": job.settings(),
        # the hyperparameters the Zoo was given: zoo_hyperparams/<algo>.yml's entry with the protocol's
        # (a rerun compares them, as "job", to decide whether the results still hold)
        "zoo_hyperparams": job.zoo_hyperparams(),
        "episodes": n_rows,
        "commands": {
            "train": shlex.join(["python", "scripts/train.py", *train_argv]),
            "evaluate": shlex.join(["python", "scripts/evaluate.py", *eval_argv]),
        },
        "seconds": seconds,
        "finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "versions": _versions(),  # at evaluation
        # at the start of training (absent for a model trained before this was recorded)
        "train_versions": _read_json(files.train_dir / TRAINED_MARKER).get("versions"),
    }
    if selected is not None:  # its rows first: the job is finished only once both are in place
        selected_staged, selected_settings = selected
        assert files.selected_csv is not None and files.selected_settings is not None
        commands = {**settings["commands"], **selected_settings["commands"]}
        selected_settings = {**settings, "commands": commands, "selected": selected_settings["selected"]}
        _write_atomic(files.selected_settings, json.dumps(selected_settings, indent=1) + "\n")
        with open(selected_staged, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(selected_staged, files.selected_csv)
        settings["selected"] = selected_settings["selected"]
    _write_atomic(files.settings, json.dumps(settings, indent=1) + "\n")
    with open(staged, "rb+") as f:
        os.fsync(f.fileno())
    os.replace(staged, files.csv)  # the commit point: the job is finished once its CSV is here
    shutil.rmtree(files.staging, ignore_errors=True)
    print(job.finished_line(n_rows, files.csv), flush=True)
    return 0


def _evaluate_selected(
    job: ProtocolJob, files: JobFiles, seconds: dict[str, float]
) -> tuple[Path, dict[str, Any]] | int:
    """
    Evaluate the job's best feasible model (``evaluation.best_feasible``) on the grid, as
    ``<label>_selected``, into the staging folder.

    :return: ``(staged CSV, what its settings file adds: the command and which evaluation was
        selected)``, or evaluate.py's exit code when it failed
    """
    from sb3_mpac.evaluation.callbacks import best_feasible_evaluation
    from sb3_mpac.evaluation.perturbed import csv_path

    staging = files.staging / "selected"
    argv = job.eval_argv(files.train_dir, staging, selected=True)
    start = time.time()
    rc = load_script(SCRIPTS / "evaluate.py").main(argv)
    if rc:
        return rc
    seconds["evaluate_selected"] = time.time() - start
    staged = csv_path(staging, job.selected_label, job.env_id)
    _check_rows(job, staged, job.selected_label)
    npz = sorted(files.train_dir.glob(f"{job.algo}/{job.env_id}_*/evaluations.npz"))
    chosen = best_feasible_evaluation(npz[-1], job.evaluation["cost_limit"]) if npz else None
    extra = {
        "commands": {"evaluate": shlex.join(["python", "scripts/evaluate.py", *argv])},
        "selected": chosen,
    }
    return staged, extra


def _snapshot_to_resume(job: ProtocolJob, files: JobFiles) -> tuple[Path | None, str | None]:
    """
    The snapshot an interrupted training of this job left, if it can be resumed: the job's training
    settings are those it started with, and the package's sources are those that wrote it.

    :return: ``(snapshot, None)``, or ``(None, why not)`` (``why`` is ``None`` when there is nothing)
    """
    from sb3_mpac.common.snapshot import LOADED_SOURCE, SnapshotError, read_snapshot_header
    from sb3_mpac.zoo import SNAPSHOT_FILE

    found = sorted(files.train_dir.glob(f"{job.algo}/{job.env_id}_*/{SNAPSHOT_FILE}"))
    if not found:
        return None, None
    if len(found) > 1:
        return None, f"{len(found)} snapshots"
    started = _read_json(files.train_dir / STARTED_MARKER)
    if started.get("train") != job.train_settings():
        return None, "its snapshot was written with other training settings"
    if "zoo_hyperparams" in started and started["zoo_hyperparams"] != job.zoo_hyperparams():
        return None, f"zoo_hyperparams/{job.algo}.yml was edited since its training started"
    now = _versions()
    changed = [k for k in _RESUME_VERSIONS if started.get("versions", {}).get(k) != now.get(k)]
    if changed:
        return None, f"its training started with other {', '.join(changed)}"
    try:
        header = read_snapshot_header(found[0])
    except (OSError, EOFError, SnapshotError, pickle.UnpicklingError) as e:
        return None, f"its snapshot cannot be read: {e}"
    if header["source"] != LOADED_SOURCE:
        return None, "its snapshot was written by other package sources"
    return found[0], None


def resume_first(
    todo: list[ProtocolJob], files: dict[str, JobFiles]
) -> tuple[list[ProtocolJob], list[ProtocolJob]]:
    """
    The jobs to run, those whose interrupted training can resume from a snapshot first (each group in its
    given order): partly trained jobs finish before new ones start, so a run stopped again keeps more
    finished results and fewer snapshots (each holds its replay buffer).

    :return: ``(the jobs in that order, the resumable ones)``
    """
    resumable = [job for job in todo if _snapshot_to_resume(job, files[job.key])[0] is not None]
    return resumable + [job for job in todo if job not in resumable], resumable


def _saved_steps(model_zip: str) -> int | None:
    """The step count a saved model's ``data`` records (``None`` if unreadable)."""
    try:
        with zipfile.ZipFile(model_zip) as z:
            return int(json.loads(z.read("data"))["num_timesteps"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


#: what must be the same for a snapshot to resume: the packages (not the git commit, which changes with
#: every commit of docs or results, nor the CPU: another CPU's rounding is recorded, in ``resumed_versions``)
_RESUME_VERSIONS = ("python", *RECORDED_PACKAGES)


def _trained_model_path(job: ProtocolJob, files: JobFiles) -> str:
    from sb3_mpac.evaluation.perturbed import find_trained_runs

    (run,) = find_trained_runs(files.train_dir, job.algo, job.env_id, [job.seed], verbose=False)
    return run.model_path


# --------------------------------------------------------------------------- the driver
@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold ``<out>/.reproduce.lock`` (refuse a second run on the same results folder)."""
    import fcntl

    out.mkdir(parents=True, exist_ok=True)
    with open(out / LOCK, "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(
                f"another reproduce.py is running on {out} (it holds {out / LOCK}); wait for it to end"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def process_job(
    job: ProtocolJob, files: JobFiles, out: Path, logs: Path, snapshot_freq: int = SNAPSHOT_FREQ
) -> ProcessJob:
    """The process that runs one job (``reproduce.py --run-job``), with its log."""
    spec = {"job": job.to_dict(), "out": str(out), "logs": str(logs), "snapshot_freq": snapshot_freq}
    train_argv = job.train_argv(files.train_dir, snapshot_freq=snapshot_freq)
    header = (
        f"{JOB_LOG_START} {datetime.datetime.now().isoformat(timespec='seconds')}: {job.name}",
        f"$ {shlex.join(['python', 'scripts/train.py', *train_argv])}",
        f"$ {shlex.join(['python', 'scripts/evaluate.py', *job.eval_argv(files.train_dir, files.staging)])}",
    )
    if files.selected_csv is not None:
        selected = job.eval_argv(files.train_dir, files.staging / "selected", selected=True)
        header = (*header, f"$ {shlex.join(['python', 'scripts/evaluate.py', *selected])}")
    return ProcessJob(
        name=job.name,
        argv=(str(SCRIPTS / "reproduce.py"), "--run-job", json.dumps(spec)),
        log_path=str(files.log),
        cwd=os.getcwd(),
        header=header,
        threads=int(job.training["threads"]),
    )


def curves_as_jobs_end(
    protocol_path: str, protocol: Protocol, out: Path, logs: Path
) -> Callable[[ProcessJob, int, float], None]:
    """
    What the parent does as each job ends: the line :func:`~sb3_mpac.jobs.announce` prints, and, when the
    job finished and the protocol evaluates during training, ``scripts/training_curves.py`` on the results
    folder, so that ``training_curves.csv`` and ``training_diagnostics.csv`` hold each finished job's rows
    from the moment it ends (the run folders and job logs they come from are not committed: a machine
    lost before the end of a protocol would lose them).
    """
    from sb3_mpac.jobs import announce

    def on_done(job: ProcessJob, rc: int, seconds: float) -> None:
        announce(job, rc, seconds)
        if rc != 0 or protocol.training["eval_freq"] <= 0:
            return
        argv = curves_command(protocol_path, out, logs)[2:]
        try:
            if load_script(SCRIPTS / "training_curves.py").main(argv):
                print(f"warning: training_curves.py {shlex.join(argv)} failed (the job's rows are kept)")
        except Exception:  # the job's rows are committed; the curves can be gathered again later
            print(f"warning: training_curves.py {shlex.join(argv)} raised:\n{traceback.format_exc()}")

    return on_done


def curves_command(protocol_path: str, out: Path, logs: Path) -> list[str]:
    """The ``scripts/training_curves.py`` command that gathers a results folder's training curves."""
    return ["python", "scripts/training_curves.py", protocol_path, "-o", str(out), "-f", str(logs)]


def report_command(protocol: Protocol, out: Path) -> list[str]:
    """The ``scripts/report.py`` command that writes the report of a results folder."""
    r = protocol.report
    return [
        "python",
        "scripts/report.py",
        str(out / EPISODES),
        "-o",
        str(out / REPORT),
        "--reference",
        r["reference"],
        "--cost-limit",
        repr(float(protocol.evaluation["cost_limit"])),  # (exact: the report runs with this argument)
        "--reps",
        str(r["reps"]),
        "--seed",
        str(r["seed"]),
    ]


def _fmt_seeds(seeds: list[int]) -> str:
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))) and len(seeds) > 2:
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(map(str, seeds))


def dry_run(
    protocol: Protocol, jobs: list[ProtocolJob], status: dict[str, str], args: argparse.Namespace
) -> int:
    """Print the plan and the compute estimate."""
    from sb3_mpac.estimate import Speed, estimate_compute, estimate_from_durations, measure_speed

    print("\nMethods:")
    for method in protocol.methods:
        own = " ".join(f"{k}={v!r}" for k, v in method.hyperparams.items())
        extra = f" (algo {method.algo}, {own})" if method.label != method.algo else ""
        print(f"  {method.label}{extra}: seeds {_fmt_seeds(list(method.seeds))}")
    print("Shared hyperparameters: " + ", ".join(f"{k}={v!r}" for k, v in protocol.shared.items()))
    for task in protocol.tasks:
        param, values = next(j for j in jobs if j.env_id == task).grid()
        print(
            f"Grid on {task}: {param} at {len(values)} values in [{values[0]:g}, {values[-1]:g}] x "
            f"{protocol.evaluation['episodes']} episodes"
        )
    print(f"\nJobs ({len(jobs)}):")
    for job in jobs:
        print(f"  [{status[job.key]}] {job.name}")
    first = jobs[0]
    files = JobFiles.of(first, Path(args.out), Path(args.log_folder))
    print(f"\nCommands of the first job ({first.name}), run in one process:")
    print(f"  $ {shlex.join(['python', 'scripts/train.py', *first.train_argv(files.train_dir)])}")
    evaluate = ["python", "scripts/evaluate.py", *first.eval_argv(files.train_dir, files.staging)]
    print(f"  $ {shlex.join(evaluate)}")
    if files.selected_csv is not None:
        selected = first.eval_argv(files.train_dir, files.staging / "selected", selected=True)
        print(f"  $ {shlex.join(['python', 'scripts/evaluate.py', *selected])}")

    speeds: dict[tuple[str, str], Speed] = {}
    groups = {(j.label, j.env_id): j for j in jobs}
    if args.updates_per_second is not None:
        if args.updates_per_second <= 0:
            print(f"error: --updates-per-second must be > 0, got {args.updates_per_second}", file=sys.stderr)
            return 2
        for group in groups:
            speeds[group] = Speed(args.updates_per_second, args.steps_per_second)
        how = f"given: {args.updates_per_second:g} updates/s" + (
            f", {args.steps_per_second:g} env steps/s" if args.steps_per_second else ""
        )
    else:
        import torch as th

        th.set_num_threads(int(protocol.training["threads"]))
        print(
            f"\nTiming the real update of each method on each task ({args.timing_seconds:g} s each, "
            f"{args.timing_device}, {th.get_num_threads()} torch thread(s)) ...",
            flush=True,
        )
        for (label, task), job in groups.items():
            speeds[(label, task)] = measure_speed(job, args.timing_seconds, args.timing_device)
            s = speeds[(label, task)]
            print(
                f"  {label} on {task}: {s.updates_per_second:.2f} updates/s, {s.steps_per_second:.0f} steps/s"
            )
        how = f"measured here ({args.timing_device}, {protocol.training['threads']} thread(s) per job)"
    todo = [j for j in jobs if status[j.key] != "done"]
    estimate, remaining = estimate_compute(jobs, speeds), estimate_compute(todo, speeds)
    print(f"\nCompute estimate (speed {how}):")
    print("| method | task | jobs | updates/job | env steps/job | updates/s | env steps/s | h/job | core-h |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in estimate.rows:
        sps = f"{row['steps_per_second']:.0f}" if row["steps_per_second"] else "-"
        print(
            f"| {row['label']} | {row['task']} | {row['jobs']} | {row['updates_per_job']} | "
            f"{row['env_steps_per_job']} | {row['updates_per_second']:.2f} | {sps} | "
            f"{row['hours_per_job']:.2f} | {row['core_hours']:.1f} |"
        )
    print(
        f"Total: {estimate.total_seconds / 3600:.1f} core-hours for {len(jobs)} jobs (one core each); "
        f"still to run: {len(todo)} jobs, {remaining.total_seconds / 3600:.1f} core-hours, at least "
        f"{remaining.wall_seconds(args.n_jobs) / 3600:.1f} h with {args.n_jobs} jobs at a time"
    )
    if not estimate.env_steps_counted:
        print("(env steps not counted: give --steps-per-second, or let the dry run measure)")
    durations = recorded_seconds(protocol.jobs(), status, Path(args.out), Path(args.log_folder))
    if todo and durations:
        at = estimate_from_durations(todo, durations, remaining)
        print(
            "\nStill to run, at the durations the finished jobs recorded (median of the training + "
            "evaluation seconds in their settings files, on the machine that ran each; at the speed above "
            "where no job of the method has finished):"
        )
        print("| method | task | jobs | finished | h/job | basis | core-h |")
        print("|---|---|---|---|---|---|---|")
        for row in at.rows:
            print(
                f"| {row['label']} | {row['task']} | {row['jobs']} | {row['finished']} | "
                f"{row['hours_per_job']:.2f} | {row['basis']} | {row['core_hours']:.1f} |"
            )
        print(
            f"Total: {at.total_seconds / 3600:.1f} core-hours, at least "
            f"{at.wall_seconds(args.n_jobs) / 3600:.1f} h with {args.n_jobs} jobs at a time"
        )
    return 0


def recorded_seconds(
    jobs: list[ProtocolJob], status: dict[str, str], out: Path, logs: Path
) -> dict[tuple[str, str], list[float]]:
    """
    The training + evaluation seconds of each finished job, per (label, task): from its settings file,
    the training's from the trained marker in its run folder where the job kept an earlier run's model
    (its settings then record the evaluation only). A job with either missing counts as none.

    :param jobs: the protocol's jobs
    :param status: :func:`job_status` of each (by key); only ``"done"`` jobs are read
    :param out: the results folder
    :param logs: the log folder
    """
    durations: dict[tuple[str, str], list[float]] = {}
    for job in jobs:
        if status.get(job.key) != "done":
            continue
        files = JobFiles.of(job, out, logs)
        try:
            seconds = json.loads(files.settings.read_text())["seconds"]
            if "train" not in seconds:
                seconds["train"] = json.loads((files.train_dir / TRAINED_MARKER).read_text())["seconds"]
            total = float(seconds["train"]) + float(seconds["evaluate"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        durations.setdefault((job.label, job.env_id), []).append(total)
    return durations


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["--run-job"]:  # inside one job's process (see process_job)
        return run_job_here(json.loads(argv[1]))
    args = build_parser().parse_args(argv)
    try:
        protocol = load_protocol(args.protocol)
        if args.n_jobs < 1:
            raise ValueError(f"--n-jobs must be >= 1, got {args.n_jobs}")
        if args.timing_seconds <= 0:
            raise ValueError(f"--timing-seconds must be > 0, got {args.timing_seconds}")
        if args.gpus_per_job < 0:
            raise ValueError(f"--gpus-per-job must be >= 0, got {args.gpus_per_job}")
        if args.steps_per_second is not None and args.steps_per_second <= 0:
            raise ValueError(f"--steps-per-second must be > 0, got {args.steps_per_second}")
        if args.snapshot_freq < 0:
            raise ValueError(f"--snapshot-freq must be >= 0 env steps (0: none), got {args.snapshot_freq}")
    except ValueError as e:  # ProtocolError is one
        print(f"error: {e}", file=sys.stderr)
        return 2
    args.out = args.out or str(protocol.default_out)
    args.log_folder = args.log_folder or str(protocol.default_logs)
    out, logs = Path(args.out), Path(args.log_folder)
    jobs = protocol.jobs()
    try:
        selected = select_jobs(jobs, args.methods, args.seeds)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    files = {job.key: JobFiles.of(job, out, logs) for job in jobs}
    status, problems = {}, []
    for job in jobs:
        status[job.key], why = job_status(job, files[job.key])
        if why:
            problems.append(why)
    known = {f.csv.name for f in files.values()}
    known |= {f.selected_csv.name for f in files.values() if f.selected_csv is not None}
    foreign = sorted(p.name for p in (out / EPISODES).glob("*.csv") if p.name not in known)
    if foreign:
        problems.append(
            f"{out / EPISODES} holds results of jobs this protocol does not have: {', '.join(foreign)} "
            "(the report would include them)"
        )
    n_done = sum(s == "done" for s in status.values())
    print(
        f"Protocol {protocol.name} ({args.protocol}): {len(jobs)} jobs, {n_done} finished, "
        f"{len(jobs) - n_done} to run; results in {out}, models and logs in {logs}",
        flush=True,
    )
    if problems:
        listed = "\n  ".join(problems)
        print(
            f"error: results in {out} do not match the protocol:\n  {listed}\nMove those files away (with "
            f"their .settings.json), or write to another results folder (-o)",
            file=sys.stderr,
        )
        return 2
    if args.dry_run:
        return dry_run(protocol, selected, status, args)

    try:
        with _locked(out):
            Path(out / "protocol.yml").write_text(Path(args.protocol).read_text())
            todo, resumable = resume_first([job for job in selected if status[job.key] != "done"], files)
            for job in selected:
                if status[job.key] == "done":
                    print(f"[skip] {job.name}: finished already")
            for job in resumable:
                print(f"[resume first] {job.name}: its interrupted training goes on from its snapshot")
            if len(selected) < len(jobs):
                n_sel = len(selected)
                print(f"Selected {n_sel} of the {len(jobs)} jobs (--methods/--seeds), {len(todo)} to run")
            processes = [process_job(job, files[job.key], out, logs, args.snapshot_freq) for job in todo]
            started_ray = False
            if args.backend == "ray" and processes:
                ray = init_ray(args.address, num_cpus=args.n_jobs if args.address is None else None)
                started_ray = True
            on_done = curves_as_jobs_end(args.protocol, protocol, out, logs)
            try:
                codes = run_jobs(
                    processes, args.backend, args.n_jobs, on_done=on_done, gpus_per_job=args.gpus_per_job
                )
            finally:
                if started_ray:
                    ray.shutdown()
    except (RuntimeError, ImportError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    failed = [job for job, (rc, _) in zip(todo, codes, strict=True) if rc != 0]
    print(f"\n{len(todo) - len(failed)} jobs finished now, {len(failed)} failed, {n_done} finished before")
    for job in failed:
        print(f"  failed: {job.name}: log {files[job.key].log}")
    if failed:
        print("Rerun the same command to run the failed jobs again (finished ones are kept); no report yet.")
        return 1
    missing = len(jobs) - n_done - len(todo)
    if missing:
        print(f"{missing} jobs of the protocol were not selected and are still to run; no report yet.")
        return 0
    if args.no_report:
        return 0
    # The report is scripts/report.py itself, run with the command it prints
    command = report_command(protocol, out)
    print(f"\nReport of {out / EPISODES} into {out / REPORT}: {shlex.join(command)}", flush=True)
    rc = load_script(SCRIPTS / "report.py").main(command[2:])
    if protocol.training["eval_freq"] > 0:  # the evaluations made during training, as curves
        command = curves_command(args.protocol, out, logs)
        print(f"\nTraining curves: {shlex.join(command)}", flush=True)
        rc = max(rc, load_script(SCRIPTS / "training_curves.py").main(command[2:]))
    return 0 if rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
