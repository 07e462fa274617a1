"""Run the grid of train + evaluate jobs (methods x envs x seeds), locally or on a Ray cluster.

Example::

    python scripts/sweep.py --algos mpac mpo crpo vdsafe ramu dr \\
        --envs CartpoleSwingup-RWRL WalkerWalk-RWRL --seeds 5 -f logs -o runs/results --report runs/report
    python scripts/sweep.py ... --backend ray --address auto     # pip install 'sb3_mpac[ray]'

One job = ``scripts/train.py --algo A --env E --seed S -uuid`` (skipped when a model of that
seed is already in the log folder) then ``scripts/evaluate.py`` for that seed (resumes), both
in one fresh Python process. A job whose model and evaluation rows all exist is skipped
without starting anything, so a rerun only does what is missing. Each job writes its output
to ``<log folder>/sweep_logs/<algo>_<env>_seed<S>.log``; a failed job is reported with that
path and the others go on (exit code 1 at the end if any failed).

The jobs run through :mod:`sb3_mpac.jobs`. Locally, jobs run as subprocesses, ``--n-jobs`` at
a time (default: the number of cores). With ``--backend ray`` each job becomes a Ray task
(``num_cpus=1``) on the cluster at ``--address``; the workers must see the same repository
path and log/result folders (a shared file system), as the jobs read and write them directly.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_mpac.jobs import ProcessJob, init_ray, load_script, run_jobs

SCRIPTS = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Job:
    """One (algo, env, seed) of the grid: the arguments of its train.py and evaluate.py runs."""

    algo: str
    env_id: str
    seed: int
    train_args: tuple[str, ...]
    eval_args: tuple[str, ...]
    log_path: str
    eval_extra: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.algo}/{self.env_id}/seed {self.seed}"

    def commands(self, trained: bool) -> list[list[str]]:
        """The equivalent command lines (what the log shows; the job runs them in one process)."""
        evaluate = ["python", "scripts/evaluate.py", *self.eval_args]
        return [evaluate] if trained else [["python", "scripts/train.py", *self.train_args], evaluate]


def build_parser() -> argparse.ArgumentParser:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("--algos", nargs="+", required=True, help="Zoo algo names")
    parser.add_argument("--envs", nargs="+", required=True, help="env ids")
    parser.add_argument("--seeds", type=int, default=5, help="number of seeds (default: 5)")
    parser.add_argument(
        "--first-seed", type=int, default=0, help="seeds are first-seed ... first-seed + seeds - 1"
    )
    parser.add_argument("-f", "--log-folder", default="logs", help="RL Zoo log folder (default: logs)")
    parser.add_argument("-o", "--out", default="runs/results", help="results folder (default: runs/results)")
    parser.add_argument(
        "--train-args", default="", help='extra train.py arguments, one string (e.g. "-n 50000")'
    )
    parser.add_argument(
        "--eval-args", default="", help='extra evaluate.py arguments, one string (e.g. "--levels 5")'
    )
    parser.add_argument("--backend", choices=["local", "ray"], default="local", help="where jobs run")
    parser.add_argument(
        "--address", default=None, help="Ray cluster address (default: ray.init's own choice)"
    )
    parser.add_argument(
        "--n-jobs", type=int, default=os.cpu_count() or 1, help="local jobs at a time (default: cores)"
    )
    parser.add_argument(
        "--report", default=None, metavar="DIR", help="run report.py on the results into DIR at the end"
    )
    return parser


def make_jobs(args: argparse.Namespace) -> list[Job]:
    """The grid, with each job's train and evaluate arguments."""
    train_extra = shlex.split(args.train_args)
    eval_extra = shlex.split(args.eval_args)
    if any(flag in train_extra for flag in ("--algo", "--env", "--seed", "-f", "--log-folder")):
        raise ValueError(
            f"--train-args must not set --algo/--env/--seed/-f (the sweep does): {args.train_args!r}"
        )
    if any(flag in eval_extra for flag in ("--algo", "--env", "--seeds", "-f", "--folder", "-o", "--out")):
        raise ValueError(
            f"--eval-args must not set --algo/--env/--seeds/-f/-o (the sweep does): {args.eval_args!r}"
        )
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    jobs = []
    for algo in args.algos:
        for env_id in args.envs:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                common = ["--algo", algo, "--env", env_id]
                # -uuid: concurrent runs never race for the same folder id
                train = [*common, "--seed", str(seed), "-f", args.log_folder, "-uuid", *train_extra]
                evaluate = [*common, "--seeds", str(seed), "-f", args.log_folder, "-o", args.out]
                evaluate += ["--n-jobs", "1", "--no-progress", *eval_extra]
                log = Path(args.log_folder) / "sweep_logs" / f"{algo}_{env_id}_seed{seed}.log"
                jobs.append(
                    Job(algo, env_id, seed, tuple(train), tuple(evaluate), str(log), tuple(eval_extra))
                )
    return jobs


def _load_script(name: str) -> Any:
    return load_script(SCRIPTS / f"{name}.py")


def _run_job_here(spec: dict[str, list[str] | None]) -> int:
    """The body of one job's process: train (unless None), then evaluate; the first failure's code."""
    if spec.get("train") is not None:
        rc = _load_script("train").main(spec["train"])
        if rc:
            return rc
    return _load_script("evaluate").main(spec["evaluate"])


def _eval_settings(eval_args: list[str]) -> dict:
    """The grid options of the evaluate command (to check for finished evaluations)."""
    parsed = _load_script("evaluate").build_parser().parse_args(["--algo", "x", "--env", "x", *eval_args])
    return {
        "levels": parsed.levels,
        "episodes": parsed.episodes,
        "parameter": parsed.parameter,
        "value_range": parsed.range,
        "label": parsed.label,
        "load_best": parsed.load_best,
    }


def job_state(job: Job, log_folder: str, out_dir: str) -> tuple[bool, bool]:
    """``(trained, evaluated)``: a model of the seed exists; every evaluation row of it exists."""
    from sb3_mpac.evaluation.perturbed import find_trained_runs, missing_episodes

    settings = _eval_settings(list(job.eval_extra))
    try:
        runs = find_trained_runs(
            log_folder, job.algo, job.env_id, [job.seed], settings["load_best"], verbose=False
        )
    except ValueError:
        return False, False
    label = settings["label"] or job.algo
    try:
        missing = missing_episodes(
            out_dir,
            label,
            runs[0].env_id,
            job.seed,
            settings["levels"],
            settings["episodes"],
            settings["parameter"],
            settings["value_range"],
        )
    except ValueError:  # an unreadable results CSV: let the job run and report it in its log
        return True, False
    return True, missing == 0


def process_job(job: Job, trained: bool) -> ProcessJob:
    """
    The process of a job (train only when not ``trained``, then evaluate, in one fresh Python
    process), its output appended to the job's log.
    """
    spec = {"train": None if trained else list(job.train_args), "evaluate": list(job.eval_args)}
    return ProcessJob(
        name=job.name,
        argv=(str(SCRIPTS / "sweep.py"), "--run-job", json.dumps(spec)),
        log_path=job.log_path,
        cwd=os.getcwd(),
        header=tuple(f"$ {shlex.join(cmd)}" for cmd in job.commands(trained)),
    )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["--run-job"]:  # inside one job's process (see process_job)
        return _run_job_here(json.loads(argv[1]))
    args = build_parser().parse_args(argv)
    import gymnasium as gym

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.envs import RWRL_IDS
    from sb3_mpac.zoo import register_zoo_algos

    algos = register_zoo_algos()
    try:
        unknown = [a for a in args.algos if a not in algos]
        if unknown:
            raise ValueError(f"Unknown algo(s) {unknown}; valid: {', '.join(sorted(algos))}")
        unknown = [e for e in args.envs if e not in gym.envs.registry]
        if unknown:
            raise ValueError(f"Unknown env(s) {unknown}; the paper's envs are {', '.join(RWRL_IDS)}")
        jobs = make_jobs(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    todo = []
    for job in jobs:
        trained, evaluated = job_state(job, args.log_folder, args.out)
        if trained and evaluated:
            print(f"[skip] {job.name}: trained and evaluated already")
        else:
            todo.append((job, trained))
    print(
        f"{len(jobs)} jobs, {len(jobs) - len(todo)} finished already, {len(todo)} to run ({args.backend})",
        flush=True,
    )
    processes = [process_job(job, trained) for job, trained in todo]
    if args.backend == "ray" and processes:
        try:
            init_ray(args.address)
        except ImportError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    codes = run_jobs(processes, args.backend, args.n_jobs)
    results = {job: code for (job, _), code in zip(todo, codes, strict=True)}
    failed = [job for job, (rc, _) in results.items() if rc != 0]
    n_ok = len(results) - len(failed)
    print(f"\n{n_ok} jobs succeeded, {len(failed)} failed, {len(jobs) - len(todo)} skipped")
    for job in failed:
        print(f"  failed: {job.name}: log {job.log_path}")
    if args.report:
        from sb3_mpac.evaluation.report import make_report

        print(f"Report of {args.out} into {args.report}:", flush=True)
        try:
            out = make_report(args.out, args.report)
        except ValueError as e:
            print(f"report failed: {e}")
            return 1
        print(out["markdown"])
        print(f"Report written to {args.report}/ (report.md, table1.md, figures)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
