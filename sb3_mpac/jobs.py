"""Run jobs, each in a fresh Python process, on a local pool or on a Ray cluster.

Shared by ``scripts/sweep.py`` (a grid of train + evaluate jobs) and ``scripts/reproduce.py`` (the
jobs of a protocol file). A :class:`ProcessJob` is one command line run as
``<python> <argv...>`` with its output appended to a log file; :func:`run_jobs` runs a list of them:

- ``backend="local"``: ``n_jobs`` subprocesses at a time (a thread pool waits on them);
- ``backend="ray"``: one Ray task (``num_cpus=1``, ``num_gpus=gpus_per_job``) per job, which starts
  the same subprocess on the worker it lands on. The workers must see the same files (a shared file
  system): the jobs read and write their folders directly. :func:`init_ray` connects to a cluster
  (``address="auto"`` or ``"host:port"``) or starts a local one.

This module is imported by Ray's workers (the task function and the job class must be importable
there, not defined in a script), so it depends on the standard library only.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

#: the backends of :func:`run_jobs`
BACKENDS: tuple[str, ...] = ("local", "ray")


@dataclass(frozen=True)
class ProcessJob:
    """
    One job: ``<python> *argv`` run in ``cwd`` with its output appended to ``log_path``.

    :param name: how messages name the job
    :param argv: the command line after the Python executable (a script path and its arguments)
    :param log_path: the job's log (created with its folder; appended to; relative to ``cwd``)
    :param cwd: the working directory of the job's process (absolute: a Ray worker has its own)
    :param header: lines written to the log before the process starts (e.g. the equivalent commands)
    :param threads: ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` of the process
    """

    name: str
    argv: tuple[str, ...]
    log_path: str
    cwd: str
    header: tuple[str, ...] = field(default=(), compare=False)
    threads: int = 1

    @property
    def log_file(self) -> Path:
        """The log's path (``log_path`` taken relative to ``cwd``)."""
        return Path(self.cwd) / self.log_path


def load_script(path: str | os.PathLike, module_name: str | None = None) -> ModuleType:
    """
    Import a script file (``scripts/train.py``, ...) as a module.

    :param path: the ``.py`` file
    :param module_name: its name in ``sys.modules`` (default ``_sb3_mpac_<stem>_script``)
    :return: the module
    """
    path = Path(path)
    name = module_name or f"_sb3_mpac_{path.stem}_script"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"Cannot load {path} as a module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses in the script look their module up
    spec.loader.exec_module(module)
    return module


def run_process_job(job: ProcessJob) -> tuple[int, float]:
    """
    Run one job in a fresh Python process (the interpreter running this function), its output
    appended to the job's log.

    :param job: what to run
    :return: ``(exit code, seconds)``
    """
    start = time.time()
    job.log_file.parent.mkdir(parents=True, exist_ok=True)
    threads = str(job.threads)
    env = dict(os.environ, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
    with open(job.log_file, "a") as log:
        for line in job.header:
            log.write(f"{line}\n")
        log.flush()
        rc = subprocess.call(
            [sys.executable, *job.argv], stdout=log, stderr=subprocess.STDOUT, env=env, cwd=job.cwd
        )
        if rc != 0:
            log.write(f"\n[sb3_mpac.jobs] job failed with exit code {rc}\n")
    return rc, time.time() - start


def announce(job: ProcessJob, rc: int, seconds: float) -> None:
    """Print one line when a job ends: done, or failed with the path of its log."""
    status = "done" if rc == 0 else f"FAILED (exit {rc}), see {job.log_path}"
    print(f"[{status}] {job.name} in {seconds:.0f}s", flush=True)


def _run_local(
    jobs: Sequence[ProcessJob], n_jobs: int, on_done: Callable[[ProcessJob, int, float], None]
) -> list[tuple[int, float]]:
    results: list[tuple[int, float]] = [(0, 0.0)] * len(jobs)
    with ThreadPoolExecutor(max_workers=max(1, min(n_jobs, len(jobs)))) as pool:
        futures = {pool.submit(run_process_job, job): i for i, job in enumerate(jobs)}
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            on_done(jobs[i], *results[i])
    return results


def import_ray() -> Any:
    """``import ray``, or an ``ImportError`` that says how to install it."""
    try:
        import ray
    except ImportError as e:
        raise ImportError(
            "--backend ray needs Ray, an optional extra: pip install 'sb3_mpac[ray]' "
            "(or pip install 'ray[default]')"
        ) from e
    return ray


def init_ray(address: str | None = None, num_cpus: int | None = None) -> Any:
    """
    Connect to a Ray cluster or start a local one.

    :param address: ``"auto"``, ``"host:port"`` or ``"ray://host:port"`` to connect; ``"local"`` to
        start a new local instance; None: ``ray.init``'s own choice (an existing local cluster, else a
        new one), or a new local instance when ``num_cpus`` is given
    :param num_cpus: CPUs of a new local instance (how many jobs run at a time there)
    :return: the ``ray`` module

    A local instance started here runs its workers at normal priority (``RAY_worker_niceness=0`` unless
    the environment sets it): Ray's default of niceness 15 starves the jobs on a machine whose cores other
    work keeps busy (measured: two tiny jobs over 900 s beside two training runs, 62 s at niceness 0).
    """
    ray = import_ray()
    os.environ.setdefault("RAY_worker_niceness", "0")  # read by the raylet that ray.init starts
    kwargs: dict[str, Any] = {"ignore_reinit_error": True}
    if num_cpus is not None and address in (None, "local"):
        if num_cpus < 1:
            raise ValueError(f"num_cpus must be >= 1, got {num_cpus}")
        address = "local"
        kwargs.update(num_cpus=num_cpus, include_dashboard=False)
    ray.init(address=address, **kwargs)
    return ray


def _run_ray(
    jobs: Sequence[ProcessJob], on_done: Callable[[ProcessJob, int, float], None], gpus_per_job: float
) -> list[tuple[int, float]]:
    ray = import_ray()
    remote = ray.remote(num_cpus=1, num_gpus=gpus_per_job)(run_process_job)
    refs = {remote.remote(job): i for i, job in enumerate(jobs)}
    results: list[tuple[int, float]] = [(0, 0.0)] * len(jobs)
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        i = refs[done[0]]
        try:
            results[i] = ray.get(done[0])
        except Exception as e:  # a worker that died is a failed job, not a failed run
            jobs[i].log_file.parent.mkdir(parents=True, exist_ok=True)
            with open(jobs[i].log_file, "a") as log:
                log.write(f"\n[sb3_mpac.jobs] ray task failed: {e!r}\n")
            results[i] = (1, 0.0)
        on_done(jobs[i], *results[i])
    return results


def run_jobs(
    jobs: Sequence[ProcessJob],
    backend: str = "local",
    n_jobs: int = 1,
    on_done: Callable[[ProcessJob, int, float], None] = announce,
    gpus_per_job: float = 0.0,
) -> list[tuple[int, float]]:
    """
    Run jobs, each in its own process; a failed job does not stop the others.

    :param jobs: what to run
    :param backend: ``"local"`` (``n_jobs`` at a time) or ``"ray"`` (call :func:`init_ray` first)
    :param n_jobs: local jobs at a time
    :param on_done: called with ``(job, exit code, seconds)`` as each job ends (default: a line printed)
    :param gpus_per_job: Ray only: GPUs each task asks for (fractions share a GPU; 0: none)
    :return: ``(exit code, seconds)`` of each job, in the order of ``jobs``
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if n_jobs < 1:
        raise ValueError(f"n_jobs must be >= 1, got {n_jobs}")
    if not jobs:
        return []
    if gpus_per_job < 0:
        raise ValueError(f"gpus_per_job must be >= 0, got {gpus_per_job}")
    if backend == "ray":
        return _run_ray(jobs, on_done, gpus_per_job)
    return _run_local(jobs, n_jobs, on_done)
