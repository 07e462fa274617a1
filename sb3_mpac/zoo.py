"""Glue between sb3_mpac and the RL Baselines3 Zoo (``rl_zoo3``).

The Zoo keeps one dict, ``rl_zoo3.ALGOS`` (name -> algorithm class), that both
``rl_zoo3.train`` and ``rl_zoo3.exp_manager`` read. :func:`register_zoo_algos` adds the
paper's methods to it, so every Zoo command (train, enjoy, ``-optimize`` aside) accepts
``--algo mpac`` and friends. ``dr`` (Domain Randomization) is the class ``MPO``: what makes
it DR is its hyperparameter file, whose ``env_kwargs`` put the uniform perturbation of the
env's test parameter over RAMU's training range on the *training* env (Queeney & Benosman 2023).

The hyperparameter files live in ``zoo_hyperparams/<algo>.yml`` at the root of the
repository; :func:`hyperparams_file` finds them.

``scripts/train.py`` runs the Zoo's training with :func:`experiment_manager_class`, the Zoo's
``ExperimentManager`` with the cost added where a Zoo user looks: ``monitor.csv`` gets the
episode cost and violation counts (:func:`sb3_mpac.envs.episode_info_keywords`) and the
evaluations are :class:`~sb3_mpac.evaluation.callbacks.CostEvalCallback`'s (``eval/mean_cost``,
``costs`` in ``evaluations.npz``). :func:`remove_empty_run` and :func:`latest_run_with_model` keep a
failed run from leaving a folder that ``enjoy.py`` would take for the latest run.
"""

from __future__ import annotations

import functools
import importlib
import shutil
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

#: the file of a run folder that holds the run's latest exact snapshot (``train.py --snapshot-freq``)
SNAPSHOT_FILE = "snapshot.pkl"

#: the ``--algo`` values this package adds to the Zoo, in the paper's Table 1 order
ZOO_ALGO_NAMES: tuple[str, ...] = ("mpo", "crpo", "dr", "vdsafe", "ramu", "mpac", "mpac_paper")

#: Zoo name -> name of the class exported by ``sb3_mpac``
_CLASS_NAMES: dict[str, str] = {
    "mpac": "MPAC",
    "mpo": "MPO",
    "crpo": "CRPO",
    "vdsafe": "VDSafe",
    "ramu": "RAMU",
    "dr": "MPO",
    "mpac_paper": "MPACPaper",
}

#: Zoo names that read another name's YAML file (the class alone makes the difference)
_SHARED_HYPERPARAMS: dict[str, str] = {"mpac_paper": "mpac"}

#: folder of the YAML files (repository root / zoo_hyperparams)
HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "zoo_hyperparams"


def algo_class(name: str) -> type[BaseAlgorithm]:
    """
    The algorithm class behind a Zoo ``--algo`` name of this package.

    :param name: one of :data:`ZOO_ALGO_NAMES`
    :return: the class (``dr`` gives ``MPO``)
    """
    if name not in _CLASS_NAMES:
        raise ValueError(f"Unknown algo {name!r}; valid sb3_mpac algos: {', '.join(ZOO_ALGO_NAMES)}")
    sb3_mpac = importlib.import_module("sb3_mpac")
    return getattr(sb3_mpac, _CLASS_NAMES[name])


def register_zoo_algos() -> dict[str, type[BaseAlgorithm]]:
    """
    Add the package's algorithms to ``rl_zoo3.ALGOS`` (in place; idempotent).

    :return: the Zoo's ``ALGOS`` dict after the update
    """
    import rl_zoo3  # the Zoo is the optional ``zoo`` extra: import it only when asked

    for name in ZOO_ALGO_NAMES:
        rl_zoo3.ALGOS[name] = algo_class(name)
    return rl_zoo3.ALGOS


def hyperparams_file(algo: str) -> Path:
    """
    The YAML hyperparameter file of one of this package's algos.

    :param algo: one of :data:`ZOO_ALGO_NAMES`
    :return: ``zoo_hyperparams/<algo>.yml`` (``mpac_paper`` reads ``mpac.yml``: its class pins the rest)
    """
    if algo not in _CLASS_NAMES:
        raise ValueError(f"Unknown algo {algo!r}; valid sb3_mpac algos: {', '.join(ZOO_ALGO_NAMES)}")
    path = HYPERPARAMS_DIR / f"{_SHARED_HYPERPARAMS.get(algo, algo)}.yml"
    if not path.is_file():
        raise FileNotFoundError(
            f"Hyperparameter file {path} not found (is sb3_mpac installed from a checkout?)"
        )
    return path


def has_flag(argv: Sequence[str], names: tuple[str, ...]) -> bool:
    """Whether a command line gives any of the flags ``names`` (as ``name value`` or ``name=value``)."""
    return any(arg in names or any(arg.startswith(f"{n}=") for n in names) for arg in argv)


def find_flag(argv: Sequence[str], names: tuple[str, ...]) -> tuple[int, int, str | None] | None:
    """
    Where the first of the flags ``names`` is on a command line, as ``name VALUE`` or ``name=VALUE``.

    :return: ``(index, entries, value)``: its position, how many entries of ``argv`` it takes (2 or 1)
        and its value (``None`` for a ``name`` with nothing after it); ``None`` if absent
    """
    for i, arg in enumerate(argv):
        for name in names:
            if arg == name:
                return i, 2, argv[i + 1] if i + 1 < len(argv) else None
            if arg.startswith(f"{name}="):
                return i, 1, arg.split("=", 1)[1]
    return None


def flag_value(argv: Sequence[str], names: tuple[str, ...]) -> str | None:
    """The value of the first of the flags ``names`` on a command line (``None`` if absent)."""
    found = find_flag(argv, names)
    return None if found is None else found[2]


def run_zoo(entry: Callable[[], object], argv: Sequence[str], prog: str) -> int:
    """
    Run a Zoo entry point (``rl_zoo3.train.train``, ``rl_zoo3.enjoy.enjoy``), which parse
    ``sys.argv``, on ``argv`` with the package's algorithms registered; ``sys.argv`` is restored after.

    :param entry: the Zoo function to call
    :param argv: its command line, without the program name
    :param prog: program name shown in the Zoo's usage messages
    :return: 0 (the Zoo raises or exits on errors)
    """
    register_zoo_algos()
    saved = sys.argv
    sys.argv = [saved[0] if saved else prog, *argv]
    try:
        entry()
    finally:
        sys.argv = saved
    return 0


@functools.cache
def experiment_manager_class() -> type:
    """
    ``rl_zoo3``'s ``ExperimentManager`` with the cost added (the class is built on first call):

    - the Monitors of the sb3_mpac envs get ``info_keywords`` for the episode cost and violation
      counts (appended to those of a ``monitor_kwargs`` hyperparameter), so ``monitor.csv`` has them;
    - the evaluation callback is :class:`~sb3_mpac.evaluation.callbacks.CostEvalCallback`, with the
      manager's ``eval_cost_limit`` (so the run folder also gets ``best_feasible_model.zip``).

    :return: the subclass
    """
    import rl_zoo3.exp_manager
    from rl_zoo3.exp_manager import ExperimentManager

    from sb3_mpac.envs import episode_info_keywords
    from sb3_mpac.evaluation.callbacks import CostEvalCallback

    class CostExperimentManager(ExperimentManager):
        """
        The Zoo's ``ExperimentManager`` whose Monitors and evaluations report the episode cost, whose
        ``-i`` continues a run (the step count, so ``learning_starts`` and schedules, goes on) and whose
        Ctrl-C says where the run stopped and how to continue it.
        """

        interrupted: bool = False
        #: env steps between exact snapshots of the run (``train.py --snapshot-freq``; 0: none)
        snapshot_freq: int = 0
        #: the evaluations' budget B for ``best_feasible_model.zip`` (``train.py --eval-cost-limit``)
        eval_cost_limit: float | None = None

        @property
        def snapshot_path(self) -> Path:
            """Where this run's snapshot goes: ``<run folder>/snapshot.pkl``."""
            return Path(self.save_path) / SNAPSHOT_FILE

        def _preprocess_hyperparams(self, hyperparams: dict[str, Any]) -> Any:
            check_zoo_keys(hyperparams)
            if self.eval_cost_limit is None:  # (no --eval-cost-limit: the budget the run trains for)
                self.eval_cost_limit = selection_budget(hyperparams)
            return super()._preprocess_hyperparams(hyperparams)

        def _load_pretrained_agent(self, hyperparams: dict[str, Any], env: Any) -> BaseAlgorithm:
            model = super()._load_pretrained_agent(hyperparams, env)
            buffer = Path(self.trained_agent).parent / "replay_buffer.pkl"
            print(f"Continuing {self.trained_agent} from step {model.num_timesteps}")
            if not buffer.exists() and hasattr(model, "replay_buffer"):
                print(
                    f"No {buffer.name} next to it: the replay buffer starts empty (updates resume at once, "
                    "on the few new transitions); run with --save-replay-buffer to keep it next time"
                )
            return model

        def learn(self, model: BaseAlgorithm) -> None:
            # The Zoo's learn, continuing the count with -i and remembering a Ctrl-C. (A copy, not a
            # wrapper of model.learn: an instance attribute would be pickled by saves during training.)
            from sb3_contrib.common.vec_env import AsyncEval  # (the Zoo depends on sb3-contrib)

            from sb3_mpac.common.snapshot import SnapshotCallback

            callbacks = list(self.callbacks or [])
            if self.snapshot_freq > 0:
                snapshots = SnapshotCallback(self.snapshot_path, self.snapshot_freq, extra={"manager": self})
                callbacks.append(snapshots)
            kwargs: dict[str, Any] = {"reset_num_timesteps": not self.continue_training}
            if callbacks:
                kwargs["callback"] = callbacks
            if self.algo == "ars" and self.n_envs > 1:  # as the Zoo
                make_env = [lambda: self.create_envs(n_envs=1, no_log=True) for _ in range(self.n_envs)]
                kwargs["async_eval"] = AsyncEval(make_env, model.policy)
            start = model.num_timesteps if self.continue_training else 0
            self._target_timesteps = start + self.n_timesteps
            self._learn(model, self.n_timesteps, kwargs)

        def resume(self, model: BaseAlgorithm, callbacks: Any, remaining: int) -> None:
            """Finish a run from its snapshot (:func:`sb3_mpac.common.snapshot.load_snapshot`'s state)."""
            self._learn(model, remaining, {"reset_num_timesteps": False, "callback": callbacks})

        def _learn(self, model: BaseAlgorithm, n_timesteps: int, kwargs: dict[str, Any]) -> None:
            if self.log_interval > -1:
                kwargs["log_interval"] = self.log_interval
            elif self.log_interval < -1:
                kwargs["log_interval"] = None
            try:
                model.learn(n_timesteps, **kwargs)
            except KeyboardInterrupt:
                self.interrupted = True
            finally:
                if self.callbacks:
                    self.callbacks[0].on_training_end()
                try:
                    model.env.close()
                except EOFError:
                    pass

        def save_trained_model(self, model: BaseAlgorithm) -> None:
            super().save_trained_model(model)
            if self.interrupted:
                print(interrupted_message(self, model), flush=True)
            elif self.snapshot_path.exists():
                self.snapshot_path.unlink()  # the run is complete: its final model replaces it

        def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False) -> Any:
            keywords = episode_info_keywords(self.env_name.gym_id)
            if keywords:
                given = tuple(self.monitor_kwargs.get("info_keywords", ()))
                added = tuple(k for k in keywords if k not in given)
                self.monitor_kwargs = {**self.monitor_kwargs, "info_keywords": given + added}
            return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)

        def create_callbacks(self) -> None:
            # the Zoo builds its EvalCallback by name in create_callbacks: swap the name for the call
            saved = rl_zoo3.exp_manager.EvalCallback
            rl_zoo3.exp_manager.EvalCallback = functools.partial(
                CostEvalCallback, cost_limit=self.eval_cost_limit
            )
            try:
                super().create_callbacks()
            finally:
                rl_zoo3.exp_manager.EvalCallback = saved

    return CostExperimentManager


def selection_budget(hyperparams: dict[str, Any]) -> float:
    """
    The budget B of a Zoo run's constrained selection (``best_feasible_model.zip``) when ``train.py
    --eval-cost-limit`` is not given: the run's ``cost_limit`` (the per-episode budget it trains for, e.g.
    10 on the toy tasks' 100-step episodes), or 100, the RWRL suite's budget, for a method without one
    (MPO, Domain Randomization). The selection judges whole evaluation episodes (the env's own
    length) against it, so it is the budget per episode where ``cost_horizon`` is the env's episode length
    (MPAC warns where it is not).
    """
    from sb3_mpac.common.arguments import HyperparameterError
    from sb3_mpac.evaluation.callbacks import check_cost_limit
    from sb3_mpac.evaluation.perturbed import DEFAULT_COST_LIMIT

    value = hyperparams.get("cost_limit", DEFAULT_COST_LIMIT)
    try:
        return check_cost_limit(float(value))
    except (TypeError, ValueError):
        raise HyperparameterError(
            f"cost_limit must be a finite number >= 0 (the budget of an episode), got {value!r}"
        ) from None


def check_zoo_keys(hyperparams: dict[str, Any]) -> None:
    """
    Raise :class:`~sb3_mpac.common.arguments.HyperparameterError` for a wrong type in the keys the Zoo
    reads itself (``n_timesteps``, ``n_envs``); the algorithm's own are checked by its ``__init__``.
    """
    from sb3_mpac.common.arguments import require_int, require_number

    if "n_timesteps" in hyperparams:
        require_number("n_timesteps", hyperparams["n_timesteps"], low_open=False)
    if "n_envs" in hyperparams:
        require_int("n_envs", hyperparams["n_envs"])


def interrupted_message(manager: Any, model: BaseAlgorithm) -> str:
    """What an interrupted ``train.py`` run prints: where it stopped, what was saved, how to go on."""
    saved = f"{manager.save_path}/{manager.env_name}.zip"
    left = max(manager._target_timesteps - model.num_timesteps, 0)
    updates = getattr(model, "_n_updates", 0)
    lines = [
        f"Interrupted at step {model.num_timesteps} of {manager._target_timesteps} ({updates} updates); "
        f"the model is saved to {saved}.",
        f"Continue it (the step count goes on from {model.num_timesteps}) with the same flags plus:",
        f"    python scripts/train.py --algo {manager.algo} --env {manager.env_name} -i {saved} -n {left}",
    ]
    from sb3_mpac.common.snapshot import read_snapshot_header

    snapshot = Path(manager.save_path) / SNAPSHOT_FILE
    if snapshot.exists():
        step = read_snapshot_header(snapshot)["num_timesteps"]
        lines.append(f"Or resume it exactly as it was at its last snapshot (step {step}):")
        lines.append(f"    python scripts/train.py --resume {snapshot}")
    if hasattr(model, "replay_buffer") and not manager.save_replay_buffer:
        lines.append(
            "The replay buffer was not saved (run with --save-replay-buffer to keep it): the continued run "
            "starts with an empty buffer."
        )
    return "\n".join(lines)


@contextmanager
def cost_experiment_manager(
    snapshot_freq: int = 0, eval_cost_limit: float | None = None
) -> Iterator[list[Any]]:
    """
    While open, ``rl_zoo3.train`` builds :func:`experiment_manager_class`'s managers instead of its own.

    :param snapshot_freq: env steps between exact snapshots of each run (0: none)
    :param eval_cost_limit: the budget B of the evaluations' constrained selection
        (``best_feasible_model.zip``; None: the run's ``cost_limit``, see :func:`selection_budget`)
    :return: (yields) the list of the managers built meanwhile (their ``save_path`` is the run folder)
    """
    import rl_zoo3.train

    created: list[Any] = []
    base = experiment_manager_class()

    class RecordedExperimentManager(base):  # type: ignore[valid-type, misc]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.snapshot_freq = snapshot_freq
            self.eval_cost_limit = eval_cost_limit
            created.append(self)

    saved = rl_zoo3.train.ExperimentManager
    rl_zoo3.train.ExperimentManager = RecordedExperimentManager
    try:
        yield created
    finally:
        rl_zoo3.train.ExperimentManager = saved


#: files the Zoo writes into a run folder before training: a folder with only these holds no results
_SETUP_FILES = frozenset({"config.yml", "args.yml", "command.txt"})


def _is_setup_file(path: Path) -> bool:
    if path.name in _SETUP_FILES:
        return True
    if path.name.endswith("monitor.csv"):  # Monitor's two header lines and no episode yet
        with path.open() as f:
            return sum(1 for _ in f) <= 2
    return False


def remove_empty_run(path: str | Path) -> bool:
    """
    Delete the folder of a failed run when nothing was saved in it: only the Zoo's setup files
    (``config.yml``, ``args.yml``, ``command.txt``, ``*monitor.csv`` without an episode), no model,
    checkpoint or evaluation. A folder with anything else is kept.

    :param path: the run folder (``logs/<algo>/<env>_<n>``)
    :return: whether it was removed
    """
    path = Path(path)
    if not path.is_dir():
        return False
    if not all(p.is_dir() or _is_setup_file(p) for p in path.rglob("*")):
        return False
    shutil.rmtree(path)
    return True


def model_file_name(
    env_id: str,
    load_best: bool = False,
    load_checkpoint: int | None = None,
    load_last_checkpoint: bool = False,
    load_best_feasible: bool = False,
) -> str:
    """
    The file of a run folder that ``rl_zoo3.enjoy`` loads (a glob pattern for the last checkpoint).

    :param env_id: the env id
    :param load_best: ``--load-best``: ``best_model.zip``
    :param load_best_feasible: ``--load-best-feasible`` (``scripts/evaluate.py``):
        ``best_feasible_model.zip``, the best evaluation within the budget
    :param load_checkpoint: ``--load-checkpoint N``: ``rl_model_N_steps.zip``
    :param load_last_checkpoint: ``--load-last-checkpoint``: any ``rl_model_*_steps.zip``
    :return: the file name or pattern (default ``<env_id>.zip``)
    """
    if load_best:
        return "best_model.zip"
    if load_best_feasible:
        from sb3_mpac.evaluation.callbacks import BEST_FEASIBLE_MODEL

        return BEST_FEASIBLE_MODEL
    if load_checkpoint is not None:
        return f"rl_model_{load_checkpoint}_steps.zip"
    if load_last_checkpoint:
        return "rl_model_*_steps.zip"
    return f"{env_id}.zip"


def run_folders(folder: str | Path, algo: str, env_id: str) -> list[tuple[int, Path]]:
    """
    The Zoo's run folders ``<folder>/<algo>/<env_id>_<n>`` of one algo and env, by run number.

    :param folder: the log folder (``-f``)
    :param algo: the ``--algo`` name
    :param env_id: the env id
    :return: ``[(n, path), ...]`` in increasing ``n``
    """
    runs = []
    for path in (Path(folder) / algo).glob(f"{env_id}_*"):
        suffix = path.name[len(env_id) + 1 :]
        if path.is_dir() and suffix.isdigit():
            runs.append((int(suffix), path))
    return sorted(runs)


def latest_run_with_model(
    folder: str | Path, algo: str, env_id: str, model_file: str
) -> tuple[int, list[Path]]:
    """
    The number of the latest run folder that holds ``model_file``, and the later folders without it.

    :param folder: the log folder (``-f``)
    :param algo: the ``--algo`` name
    :param env_id: the env id
    :param model_file: file name or glob pattern (see :func:`model_file_name`)
    :return: ``(n, skipped)``; ``n`` is 0 when no run folder holds the file
    """
    skipped: list[Path] = []
    for number, path in reversed(run_folders(folder, algo, env_id)):
        if any(path.glob(model_file)):
            return number, skipped
        skipped.append(path)
    return 0, skipped
