"""Exact snapshots of a training run, so that a killed run resumes where it was, bit for bit.

A snapshot is one file holding everything the rest of a ``learn`` call depends on: the algorithm
(networks, optimizers, duals, the safety switch's state, the replay buffer, the step and update
counts, the last observation), its envs (the dm_control physics and each env's random state), the
callbacks (evaluation lists, their own envs), the logger with the values recorded but not yet
written, and the global random states of Python, NumPy and torch. It is taken between two
iterations of SB3's off-policy loop (after an update phase, before the next rollout), so the resumed
run makes the same env steps and updates as the run that was not interrupted: on the same machine
and code, the final model is equal to the uninterrupted run's (``tests/test_snapshot.py`` checks it).

Files a run writes as it goes (Monitor's ``monitor.csv``, the logger's ``progress.csv``) are stored
as their path and size: on load each is cut back to its size at the snapshot and reopened for
writing at its end, so the rows the killed process wrote after the snapshot are dropped, not doubled.

Plain SB3 use::

    from sb3_mpac.common.snapshot import SnapshotCallback, load_snapshot

    model.learn(500_000, callback=[eval_callback, SnapshotCallback("run/snapshot.pkl", 10_000)])
    # ... the process is killed; later, in a new process:
    state = load_snapshot("run/snapshot.pkl")
    model = state["model"]
    model.learn(state["remaining"], callback=state["callbacks"], reset_num_timesteps=False)

``scripts/train.py --snapshot-freq N`` writes ``<run folder>/snapshot.pkl`` every N steps and
``scripts/train.py --resume <run folder>/snapshot.pkl`` finishes the run; ``scripts/reproduce.py``
does both for its jobs. A snapshot resumes only under the code that wrote it (a hash of the
package's sources is stored in it and compared on load; the modules that run only before or after
training, :data:`TRAINING_INDEPENDENT_SOURCES`, are left out of it).
"""

from __future__ import annotations

import hashlib
import io
import os
import pickle
import random
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.monitor import ResultsWriter
from stable_baselines3.common.vec_env import VecNormalize

#: bumped when the layout of a snapshot file changes
SNAPSHOT_FORMAT = 1


class SnapshotError(RuntimeError):
    """A snapshot cannot be written (an object of the run does not pickle) or resumed here."""


#: the package's modules that a training run's trajectory does not depend on (the job runner, the protocol
#: files' reader, the compute estimate, the report, the curves and the training-log parser: they run before
#: or after training), left out of :func:`source_hash`, so that editing them keeps the snapshots of
#: interrupted runs resumable
TRAINING_INDEPENDENT_SOURCES = (
    "jobs.py",
    "protocol.py",
    "estimate.py",
    "evaluation/report.py",
    "evaluation/curves.py",
    "evaluation/train_log.py",
)


def source_hash(root: str | Path | None = None) -> str:
    """
    SHA-256 of the package's Python sources (relative paths and contents), in a stable order, now, except
    :data:`TRAINING_INDEPENDENT_SOURCES`.

    :param root: the package folder (default: this installed ``sb3_mpac``)
    """
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if path.relative_to(root).as_posix() in TRAINING_INDEPENDENT_SOURCES:
            continue
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


#: the sources as this process loaded them (hashed at import, which is at the start of a training run):
#: a file edited while the run goes on does not make its snapshots look like the edited code's
LOADED_SOURCE = source_hash()


# --------------------------------------------------------------------------- open files
def _std_stream(name: str) -> Any:
    return getattr(sys, name)


def _written_size(stream: Any) -> tuple[str, int]:
    stream.flush()
    return os.path.realpath(stream.name), os.fstat(stream.fileno()).st_size


def _cut_back(path: str, size: int) -> None:
    """Truncate ``path`` to ``size`` bytes (what it held at the snapshot)."""
    if not os.path.exists(path) or os.path.getsize(path) < size:
        found = os.path.getsize(path) if os.path.exists(path) else None
        raise SnapshotError(f"{path}: held {size} bytes at the snapshot, now {found}: it was removed or cut")
    with open(path, "r+b") as f:
        f.truncate(size)


def _reopen(path: str, size: int, mode: str, newline: str | None) -> Any:
    """A file the run was writing, cut back to its size at the snapshot and open at its end."""
    _cut_back(path, size)
    binary = "b" in mode
    if "a" in mode:
        return open(path, mode, newline=None if binary else newline)  # noqa: SIM115 (the run closes it)
    f = open(path, "r+b") if binary else open(path, "r+", newline=newline)  # noqa: SIM115
    f.seek(0, os.SEEK_END)
    return f


def _results_writer(path: str, size: int, fieldnames: tuple[str, ...]) -> ResultsWriter:
    """Monitor's writer of ``monitor.csv``, reopened without writing its header again."""
    import csv

    writer = ResultsWriter.__new__(ResultsWriter)
    writer.file_handler = _reopen(path, size, "at", "\n")
    writer.logger = csv.DictWriter(writer.file_handler, fieldnames=fieldnames)
    return writer


def _summary_writer(log_dir: str) -> Any:
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(log_dir=log_dir)


def _bare(cls: type) -> Any:
    return cls.__new__(cls)


def _set_vec_normalize(obj: Any, state: dict[str, Any]) -> None:
    import inspect

    vars(obj).update(state)
    obj.class_attributes = dict(inspect.getmembers(type(obj)))  # as VecEnvWrapper.__init__ sets it


class _SnapshotPickler(cloudpickle.Pickler):
    """
    cloudpickle, with open files stored as (path, size), the standard streams by name, and SB3's
    ``VecNormalize`` whole (its own pickling leaves out the env it wraps, for ``save``/``load``).
    """

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, VecNormalize):
            state = {k: v for k, v in vars(obj).items() if k != "class_attributes"}
            return _bare, (type(obj),), state, None, None, _set_vec_normalize
        if isinstance(obj, ResultsWriter):
            path, size = _written_size(obj.file_handler)
            return _results_writer, (path, size, tuple(obj.logger.fieldnames))
        if isinstance(obj, io.IOBase):
            for name in ("stdout", "stderr", "__stdout__", "__stderr__"):
                if obj is getattr(sys, name):
                    return _std_stream, (name,)
            mode = getattr(obj, "mode", "")
            if obj.closed or not isinstance(getattr(obj, "name", None), str) or not set(mode) & set("wa+"):
                raise SnapshotError(f"cannot snapshot {obj!r}: only files the run writes can be reopened")
            path, size = _written_size(obj)
            return _reopen, (path, size, mode, None)
        if type(obj).__name__ == "SummaryWriter" and hasattr(obj, "log_dir"):
            return _summary_writer, (obj.log_dir,)
        return super().reducer_override(obj)


# --------------------------------------------------------------------------- callbacks
def _all_callbacks(callbacks: Any) -> list[BaseCallback]:
    """Every callback in ``callbacks`` (a callback, a list, a ``CallbackList``) and in their children."""
    found: list[BaseCallback] = []
    todo = list(callbacks) if isinstance(callbacks, list | tuple) else [callbacks]
    while todo:
        cb = todo.pop()
        if not isinstance(cb, BaseCallback) or any(cb is f for f in found):
            continue
        found.append(cb)
        if isinstance(cb, CallbackList):
            todo.extend(cb.callbacks)
        for value in vars(cb).values():
            if isinstance(value, BaseCallback):
                todo.append(value)
    return found


def _rng_states() -> dict[str, Any]:
    states: dict[str, Any] = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),  # noqa: NPY002 (SB3 samples its buffers with np.random)
        "torch": th.get_rng_state(),
    }
    if th.cuda.is_available() and th.cuda.is_initialized():
        states["cuda"] = th.cuda.get_rng_state_all()
    return states


def _set_rng_states(states: dict[str, Any]) -> None:
    random.setstate(states["python"])
    np.random.set_state(states["numpy"])  # noqa: NPY002
    th.set_rng_state(states["torch"])
    if "cuda" in states:
        th.cuda.set_rng_state_all(states["cuda"])


# --------------------------------------------------------------------------- files
def save_snapshot(
    path: str | Path,
    model: Any,
    callbacks: Any = None,
    info: dict[str, Any] | None = None,
    in_learn: bool = True,
    **extra: Any,
) -> None:
    """
    Write a snapshot of ``model`` (its envs and replay buffer included), ``callbacks`` and the global
    random states to ``path``, atomically (a killed write leaves the previous snapshot in place).

    Call it only between two iterations of the training loop (:class:`SnapshotCallback` does), or
    between two ``learn`` calls (``in_learn=False``).

    :param path: the snapshot file
    :param model: the algorithm, inside a ``learn`` call
    :param callbacks: the callbacks given to ``learn`` (their ``locals``/``globals`` are not stored:
        ``learn`` sets them again)
    :param info: JSON-able entries added to the header (:func:`read_snapshot_header`)
    :param in_learn: taken inside a ``learn`` call, whose rest ``load_snapshot``'s caller runs with
        ``reset_num_timesteps=False``; ``False``: between two ``learn`` calls
    :param extra: more objects to store with them (e.g. the RL Zoo's experiment manager)
    :raises SnapshotError: an object of the run cannot be stored
    """
    path = Path(path)
    header = {
        "format": SNAPSHOT_FORMAT,
        "num_timesteps": int(model.num_timesteps),
        "total_timesteps": int(model._total_timesteps),
        "source": LOADED_SOURCE,
        "algo": type(model).__name__,
        "in_learn": bool(in_learn),
        **(info or {}),
    }
    state = {
        "model": model,
        "callbacks": callbacks,
        "extra": extra,
        "custom_logger": bool(getattr(model, "_custom_logger", False)),
        "rng": _rng_states(),
    }
    saved = [(cb, cb.locals, cb.globals) for cb in _all_callbacks(callbacks) if hasattr(cb, "locals")]
    tmp = path.with_name(f".{path.name}.tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        for cb, _, _ in saved:
            cb.locals, cb.globals = {}, {}
        with open(tmp, "wb") as f:
            pickle.dump(header, f)
            _SnapshotPickler(f, protocol=pickle.HIGHEST_PROTOCOL).dump(state)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:  # nothing half-written is left behind, whatever stopped the write
        tmp.unlink(missing_ok=True)
        if not isinstance(e, Exception):  # (KeyboardInterrupt, SystemExit: not a snapshot error)
            raise
        raise SnapshotError(
            f"cannot snapshot this run ({type(e).__name__}: {e}); snapshots need picklable envs, "
            "callbacks and logger outputs (no progress bar, no compiled or CUDA-graph networks)"
        ) from e
    finally:
        for cb, locals_, globals_ in saved:
            cb.locals, cb.globals = locals_, globals_


def read_snapshot_header(path: str | Path) -> dict[str, Any]:
    """The snapshot's header (format, step count, target step count, source hash, algo), read alone."""
    with open(path, "rb") as f:
        header = pickle.load(f)
    if not isinstance(header, dict) or header.get("format") != SNAPSHOT_FORMAT:
        raise SnapshotError(f"{path}: not a snapshot of format {SNAPSHOT_FORMAT}")
    return header


def load_snapshot(path: str | Path, check_source: bool = True) -> dict[str, Any]:
    """
    Load a snapshot and set the global random states to the snapshot's, so that the next
    ``model.learn(state["remaining"], callback=state["callbacks"], reset_num_timesteps=False)``
    goes on as the interrupted run would have.

    :param path: the snapshot file
    :param check_source: refuse a snapshot written by other package sources (a resumed run would mix
        two versions of the code)
    :return: ``{"model", "callbacks", "extra", "remaining", "num_timesteps", "header"}``
    :raises SnapshotError: not a snapshot, other sources, or a file of the run that was cut since
    """
    header = read_snapshot_header(path)
    if check_source and header["source"] != LOADED_SOURCE:
        raise SnapshotError(
            f"{path} was written by other sources of sb3_mpac (hash {header['source'][:12]}, here "
            f"{LOADED_SOURCE[:12]}): resuming would mix two versions of the code; restart the run"
        )
    with open(path, "rb") as f:
        pickle.load(f)  # the header
        state = pickle.load(f)
    model = state["model"]
    # learn() configures a new logger unless the model has its own: keep the stored one (its values
    # recorded before the snapshot are written at the next dump, as without the interruption) until
    # training starts, when SnapshotCallback gives the model its own flag back
    if header["in_learn"]:
        for cb in _all_callbacks(state["callbacks"]):
            if isinstance(cb, SnapshotCallback):
                cb._custom_logger_after_resume = state["custom_logger"]
        model._custom_logger = True
    _set_rng_states(state["rng"])
    remaining = header["total_timesteps"] - header["num_timesteps"]
    return {
        "model": model,
        "callbacks": state["callbacks"],
        "extra": state["extra"],
        "remaining": remaining,
        "num_timesteps": header["num_timesteps"],
        "header": header,
    }


class SnapshotCallback(BaseCallback):
    """
    Write a snapshot (:func:`save_snapshot`) every ``every`` env steps, at the first boundary
    between two iterations of the training loop at or after each multiple of ``every``. A snapshot
    that cannot be written (:class:`SnapshotError`) is a warning: the training goes on without them.

    It stores the callbacks of the ``learn`` call it is part of (``learn``'s ``callback``, itself
    included), and ``extra`` objects beside them.

    :param path: the snapshot file (replaced by each new snapshot)
    :param every: env steps between snapshots (> 0)
    :param extra: objects stored with each snapshot (e.g. the RL Zoo's experiment manager)
    :param verbose: 1: print a line per snapshot
    """

    def __init__(
        self, path: str | Path, every: int, extra: dict[str, Any] | None = None, verbose: int = 1
    ) -> None:
        super().__init__(verbose)
        if isinstance(every, bool) or not isinstance(every, int | np.integer) or every <= 0:
            raise ValueError(f"SnapshotCallback: every must be a positive number of env steps, got {every!r}")
        self.path, self.every = Path(path), int(every)
        self.extra = dict(extra or {})
        self._learn_callbacks: Any = None
        self._next: int | None = self.every  # None: snapshots failed and stopped
        self._custom_logger_after_resume: bool | None = None
        #: seconds of training before the current learn call (the earlier segments of a resumed run)
        self._seconds_before = 0.0
        self._started = time.monotonic()

    def _on_training_start(self) -> None:
        self._started = time.monotonic()
        if self._custom_logger_after_resume is not None:
            self.model._custom_logger = self._custom_logger_after_resume
            self._custom_logger_after_resume = None
        self._next = (self.model.num_timesteps // self.every + 1) * self.every
        if self._learn_callbacks is None:
            self._learn_callbacks = self.locals.get("callback")

    def _on_rollout_start(self) -> None:
        # SB3's off-policy loop calls this at the start of each rollout, after the previous updates
        if self._next is not None and self.model.num_timesteps >= self._next:
            self._next = (self.model.num_timesteps // self.every + 1) * self.every
            seconds = self._seconds_before + time.monotonic() - self._started
            # stored as the resumed run's starting point (the segment that follows adds its own)
            self._seconds_before, self._started = seconds, time.monotonic()
            try:
                save_snapshot(
                    self.path,
                    self.model,
                    self._learn_callbacks,
                    info={"train_seconds": seconds},
                    **self.extra,
                )
            except SnapshotError as e:  # the training goes on, as it would without snapshots
                self._next = None
                warnings.warn(f"{e}; the run goes on without snapshots", stacklevel=2)
                return
            if self.verbose >= 1:
                print(f"[snapshot] step {self.model.num_timesteps}: {self.path}", flush=True)

    def _on_step(self) -> bool:
        return True
