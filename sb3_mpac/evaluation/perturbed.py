"""Perturbed evaluation (paper Section 6, Appendix E, Table 4).

Every trained seed of a method found in an RL Zoo log folder is run on the env's test
range of one physical parameter: by default ``levels = 21`` evenly spaced values of the
Table 4 range (the nominal value included), ``episodes = 3`` deterministic episodes per
value (Table 2). Each episode becomes one CSV row:

``algo, env, seed, parameter, value, episode, return, cost, safe, length, reward_<name>...``

where ``cost`` is the undiscounted episode sum of ``info["cost"]``, ``safe`` is
``cost <= cost_limit`` (budget B = 100 per episode of the env's own length, 1000 steps for the
RWRL suite), ``length`` the number of steps and the ``reward_<name>`` columns the episode sums of
``info["vector_reward"]`` (Appendix G).

Episodes cut short with ``max_episode_steps`` (quick checks) are judged against the budget scaled
to the cut: ``safe`` is ``cost <= B * max_episode_steps / natural_length``, where
``natural_length`` is the env's own episode length (its ``TimeLimit``, see
:func:`natural_episode_length`); see :func:`effective_cost_limit`. The budget is never scaled up,
and it is scaled by the configured cut, not by each episode's length: an episode that ends early by
termination (a fallen walker) keeps the cut's budget. The evaluation says so in a warning naming
the cut, the natural length and the scaled budget.

One CSV per (method label, env): ``<out_dir>/<label>_<env>.csv``. Rows are appended as
soon as a (seed, value) group finishes, under a file lock, so several evaluations (a
sweep) can write to the same file, and a rerun skips every row whose
``(algo, env, seed, parameter, value, episode)`` is already there. Beside each CSV,
``<label>_<env>.settings.json`` records the settings that shape its rows (``cost_limit``,
``eval_seed``, ``max_episode_steps``) and the budget ``safe`` was judged against
(``effective_cost_limit``: ``cost_limit``, scaled when episodes are cut); a rerun with other settings
is refused instead of mixing its rows with the earlier ones (a quick check's short episodes with
full ones, say). Settings files of earlier versions, without ``effective_cost_limit``, are still
read and accepted (a warning says when their cut rows were judged against the unscaled budget).

Episode ``k`` of every method, seed and value starts from ``reset(seed=eval_seed + k)``:
all methods face the same initial states (common random numbers).
"""

from __future__ import annotations

import contextlib
import csv
import glob
import json
import os
import pickle
import re
import warnings
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

try:  # POSIX file locks keep concurrent writers (a sweep) from interleaving rows
    import fcntl
except ImportError:  # pragma: no cover - Windows: no locking
    fcntl = None  # type: ignore[assignment]

DEFAULT_LEVELS = 21
DEFAULT_EPISODES = 3
DEFAULT_COST_LIMIT = 100.0
DEFAULT_EVAL_SEED = 1000

#: columns every results CSV starts with; the reward components follow
BASE_COLUMNS: tuple[str, ...] = (
    "algo",
    "env",
    "seed",
    "parameter",
    "value",
    "episode",
    "return",
    "cost",
    "safe",
    "length",
)
REWARD_PREFIX = "reward_"
#: the columns that identify one episode (what a rerun skips)
KEY_COLUMNS: tuple[str, ...] = ("algo", "env", "seed", "parameter", "value", "episode")
#: the evaluation settings that shape a row, kept beside each CSV (see :func:`check_settings`)
SETTINGS: tuple[str, ...] = ("cost_limit", "eval_seed", "max_episode_steps")
#: settings derived from :data:`SETTINGS` and the env, also recorded; files of earlier versions lack
#: them, so they are compared only when the file has them
DERIVED_SETTINGS: tuple[str, ...] = ("effective_cost_limit",)


@dataclass(frozen=True)
class TrainedRun:
    """
    One trained seed found in an RL Zoo log folder.

    :param algo: the Zoo ``--algo`` name (picks the class that loads the model)
    :param label: the method's name in the CSV (``algo`` unless relabelled, e.g. ``mpac_fixed``)
    :param env_id: the Gymnasium id it was trained on
    :param seed: the training seed (from the run's ``args.yml``)
    :param run_dir: ``<log_folder>/<algo>/<env_id>_<n>``
    :param model_path: the zip to load
    :param env_kwargs: the training env's kwargs without ``perturb_spec``
    """

    algo: str
    label: str
    env_id: str
    seed: int
    run_dir: str
    model_path: str
    env_kwargs: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)


def canonical_value(value: float) -> float:
    """The value as written to and compared in the CSV (12 significant digits)."""
    return float(f"{float(value):.12g}")


def csv_path(out_dir: str | os.PathLike, label: str, env_id: str) -> Path:
    """Where the rows of one (method label, env) go."""
    return Path(out_dir) / f"{label}_{env_id}.csv"


def perturbation_values(
    env_id: str,
    levels: int = DEFAULT_LEVELS,
    parameter: str | None = None,
    value_range: Sequence[float] | None = None,
) -> tuple[str, np.ndarray]:
    """
    The evaluation grid of one env: ``levels`` evenly spaced values of the test range.

    With the defaults this is the paper's Table 4 range (``sb3_mpac.envs.test_perturbation``);
    the nominal value is added when the spacing misses it (even ``levels``).

    :param env_id: a registered id with a Table 4 test range (or pass ``parameter`` and ``value_range``)
    :param levels: number of evenly spaced values (>= 1; 1 gives the nominal value alone)
    :param parameter: another physical parameter to sweep instead of Table 4's
    :param value_range: ``(low, high)`` of that parameter
    :return: ``(parameter, sorted values)``
    """
    if not isinstance(levels, int | np.integer) or levels < 1:
        raise ValueError(f"levels must be a positive integer, got {levels!r}")
    if (parameter is None) != (value_range is None):
        raise ValueError(
            f"Pass both parameter and value_range (--parameter and --range of evaluate.py), or neither for "
            f"the Table 4 range; got parameter={parameter!r}, value_range={value_range!r}"
        )
    nominal: float | None = None
    if parameter is None:
        from sb3_mpac.envs import test_perturbation

        parameter, low, high, nominal = test_perturbation(env_id)
    else:
        if len(value_range) != 2 or not float(value_range[0]) <= float(value_range[1]):
            raise ValueError(f"value_range must be (low, high) with low <= high, got {value_range!r}")
        low, high = float(value_range[0]), float(value_range[1])
    if levels == 1:
        values = np.array([nominal if nominal is not None else (low + high) / 2.0])
    else:
        values = np.linspace(low, high, levels)
        if nominal is not None and not np.isclose(values, nominal, rtol=1e-9, atol=1e-12).any():
            values = np.sort(np.append(values, nominal))
    return parameter, np.array([canonical_value(v) for v in values])


# --------------------------------------------------------------------------- finding runs
def _is_run_folder(name: str, env_id: str) -> bool:
    """``<env>_<n>`` or ``<env>_<n>_<uuid>`` (the Zoo's ``-uuid``)."""
    return re.fullmatch(re.escape(env_id) + r"_(\d+)(_.+)?", name) is not None


def _load_yaml(path: str) -> dict[str, Any]:
    with open(path) as f:
        return yaml.load(f, Loader=yaml.UnsafeLoader) or {}  # the Zoo writes OrderedDicts


def find_trained_runs(
    log_folder: str | os.PathLike,
    algo: str,
    env_id: str,
    seeds: Sequence[int] | None = None,
    load_best: bool = False,
    label: str | None = None,
    verbose: bool = True,
    load_best_feasible: bool = False,
) -> list[TrainedRun]:
    """
    Every trained seed of ``algo`` on ``env_id`` in an RL Zoo log folder.

    Run folders without a model (training unfinished or failed) are reported and skipped;
    two runs with the same seed keep the newest (reported). Raises ``ValueError`` when nothing
    can be evaluated, naming what was searched and what is there.

    :param log_folder: the Zoo's ``-f`` folder (``logs``)
    :param algo: Zoo algo name (``logs/<algo>/``)
    :param env_id: env id (``logs/<algo>/<env_id>_<n>/``)
    :param seeds: keep only these training seeds (None: all)
    :param load_best: load ``best_model.zip`` (the Zoo's EvalCallback) instead of the final model
    :param label: the method's name in the CSV (default ``algo``)
    :param verbose: print what is skipped
    :param load_best_feasible: load ``best_feasible_model.zip`` (the best evaluation within the budget,
        :class:`~sb3_mpac.evaluation.callbacks.CostEvalCallback` with a ``cost_limit``)
    :return: runs sorted by seed
    """
    if load_best and load_best_feasible:
        raise ValueError("load_best and load_best_feasible: choose one model file")
    from sb3_mpac.zoo import model_file_name

    model_name = model_file_name(env_id, load_best=load_best, load_best_feasible=load_best_feasible)
    algo_dir = Path(log_folder) / algo
    if not algo_dir.is_dir():
        present = (
            sorted(p.name for p in Path(log_folder).iterdir() if p.is_dir())
            if Path(log_folder).is_dir()
            else []
        )
        raise ValueError(
            f"No folder {algo_dir} (algo {algo!r} was never trained in {log_folder!r}); "
            f"algos found there: {present or 'none'}"
        )
    found: dict[int, tuple[tuple[float, str], TrainedRun]] = {}
    folders = sorted(p for p in algo_dir.iterdir() if p.is_dir() and _is_run_folder(p.name, env_id))
    for run_dir in folders:
        model_path = run_dir / model_name
        args_path = run_dir / env_id / "args.yml"
        if not model_path.is_file() or not args_path.is_file():
            if verbose:
                missing = model_path if not model_path.is_file() else args_path
                print(f"skipping {run_dir}: no {missing.name} (training unfinished or failed?)")
            continue
        args = _load_yaml(str(args_path))
        seed = int(args["seed"])
        if seeds is not None and seed not in seeds:
            continue
        config_path = run_dir / env_id / "config.yml"
        config = _load_yaml(str(config_path)) if config_path.is_file() else {}
        for key in ("env_wrapper", "frame_stack", "vec_env_wrapper"):
            if config.get(key):
                raise ValueError(
                    f"{run_dir} was trained with {key}={config[key]!r}, which evaluate does not support"
                )
        env_kwargs = dict(config.get("env_kwargs") or {})
        env_kwargs.update(args.get("env_kwargs") or {})
        env_kwargs.pop("perturb_spec", None)  # DR's training perturbation is replaced by the test value
        run = TrainedRun(algo, label or algo, env_id, seed, str(run_dir), str(model_path), env_kwargs)
        order = (model_path.stat().st_mtime, run_dir.name)  # newest model wins (also for -uuid folders)
        if seed in found:
            older, newer = sorted([found[seed], (order, run)], key=lambda item: item[0])
            if verbose:
                print(f"skipping {older[1].run_dir}: same seed {seed} as the newer {newer[1].run_dir}")
            found[seed] = newer
        else:
            found[seed] = (order, run)
    if not found:
        listed = [p.name for p in folders] or sorted(p.name for p in algo_dir.iterdir())
        what = f"with seeds {list(seeds)} " if seeds is not None else ""
        raise ValueError(
            f"No trained model {what}for {algo} on {env_id} under {algo_dir} "
            f"(looked for {env_id}_<n>/{model_name}); found: {listed or 'nothing'}"
        )
    return [found[s][1] for s in sorted(found)]


# --------------------------------------------------------------------------- CSV handling
@contextlib.contextmanager
def _locked(path: Path, mode: str, exclusive: bool) -> Iterator[Any]:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, mode, newline="") as f:
        if fcntl is not None:
            fcntl.flock(f, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield f
        finally:
            if fcntl is not None:
                fcntl.flock(f, fcntl.LOCK_UN)


def read_done_keys(path: str | os.PathLike) -> set[tuple]:
    """
    The episode keys ``(algo, env, seed, parameter, value, episode)`` already in a results CSV.

    :param path: a CSV written by :func:`evaluate_runs` (missing file: empty set)
    :return: the set of keys (``value`` canonicalised with :func:`canonical_value`)
    """
    path = Path(path)
    if not path.is_file():
        return set()
    keys: set[tuple] = set()
    with _locked(path, "r", exclusive=False) as f:
        reader = csv.DictReader(f)
        missing = [c for c in KEY_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(
                f"{path} is not a results CSV: missing columns {missing} (header {reader.fieldnames})"
            )
        for row in reader:
            try:
                keys.add(_row_key(row))
            except (TypeError, ValueError) as e:
                raise ValueError(
                    f"{path} line {reader.line_num}: malformed row {row!r} ({e}); fix or delete that line"
                ) from e
    return keys


def settings_path(path: str | os.PathLike) -> Path:
    """The settings file of a results CSV: ``<label>_<env>.settings.json`` beside it."""
    return Path(path).with_suffix(".settings.json")


def read_settings(path: str | os.PathLike) -> dict[str, Any] | None:
    """The evaluation settings recorded for a results CSV (None when there is no settings file)."""
    sidecar = settings_path(path)
    if not sidecar.is_file():
        return None
    try:
        return dict(json.loads(sidecar.read_text()))
    except (ValueError, TypeError) as e:
        raise ValueError(f"{sidecar} is not a settings file ({e}); fix or delete it") from e


def check_settings(path: str | os.PathLike, settings: dict[str, Any]) -> None:
    """
    Make sure new rows for the CSV ``path`` come from the same ``settings`` as the rows already there,
    and record them.

    A CSV that does not exist yet takes ``settings``. An existing one whose recorded settings differ
    raises ``ValueError`` (its rows and the new ones would mix); one without a settings file (written
    by an earlier version) warns and takes ``settings``. The :data:`DERIVED_SETTINGS`
    (``effective_cost_limit``) are compared only where the recorded file has them: a file of an
    earlier version without them is accepted as it is (and kept), with a warning when its rows were
    judged against another budget than the new ones (episodes cut by an earlier version were judged
    against the unscaled ``cost_limit``).

    :param path: the results CSV
    :param settings: the :data:`SETTINGS` values, and the :data:`DERIVED_SETTINGS` ones where known
    """
    path, sidecar = Path(path), settings_path(path)
    saved = read_settings(path) if path.is_file() else None
    if saved is not None:
        differ = [name for name in SETTINGS if saved.get(name) != settings[name]]
        if not differ:  # the derived ones only when nothing they derive from differs (clearer message)
            differ = [
                name
                for name in DERIVED_SETTINGS
                if name in saved and name in settings and saved[name] != settings[name]
            ]
        if differ:
            then = ", ".join(f"{name}={saved.get(name)!r}" for name in differ)
            now = ", ".join(f"{name}={settings[name]!r}" for name in differ)
            raise ValueError(
                f"{path} holds episodes evaluated with {then}; this evaluation asks for {now}, and its "
                f"rows would mix with them. Write to another output folder (-o), pass the same "
                f"settings, or delete {path} and {sidecar.name} to evaluate again"
            )
        budget = settings.get("effective_cost_limit")
        if "effective_cost_limit" not in saved and budget is not None and budget != settings["cost_limit"]:
            warnings.warn(
                f"{sidecar} (written by an earlier version) does not record effective_cost_limit: the "
                f"episodes already in {path.name} were judged safe against cost_limit="
                f"{settings['cost_limit']:g} although cut at {settings['max_episode_steps']} steps; the "
                f"new ones are judged against the scaled budget {budget:g}",
                stacklevel=3,
            )
        return
    if path.is_file():
        warnings.warn(
            f"{path} has no {sidecar.name} (written by an earlier version): the settings of its episodes "
            f"are unknown; assuming they match this evaluation's {settings}",
            stacklevel=3,
        )
    sidecar.parent.mkdir(parents=True, exist_ok=True)
    partial = sidecar.with_name(f"{sidecar.name}.{os.getpid()}.tmp")
    partial.write_text(json.dumps(settings, indent=1) + "\n")
    os.replace(partial, sidecar)  # whole or not at all, also with concurrent writers


def _row_key(row: dict[str, Any]) -> tuple:
    for name in KEY_COLUMNS:
        if row.get(name) in (None, ""):
            raise ValueError(f"empty {name!r}")
    return (
        str(row["algo"]),
        str(row["env"]),
        int(row["seed"]),
        str(row["parameter"]),
        canonical_value(float(row["value"])),
        int(row["episode"]),
    )


def append_rows(path: str | os.PathLike, rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> None:
    """
    Append rows to a results CSV under an exclusive lock, writing the header to a new file.

    :param path: the CSV
    :param rows: dicts with exactly ``columns`` as keys
    :param columns: the header; must equal the existing file's header
    """
    path = Path(path)
    with _locked(path, "a+", exclusive=True) as f:
        f.seek(0)
        header = f.readline().strip()
        if header and header.split(",") != list(columns):
            raise ValueError(f"{path} has columns {header.split(',')}, expected {list(columns)}")
        writer = csv.DictWriter(f, fieldnames=list(columns))
        if not header:
            writer.writeheader()
        writer.writerows(rows)
        f.flush()


# --------------------------------------------------------------------------- episodes
def _reward_names(env: gym.Env, n_components: int) -> list[str]:
    try:
        names = list(env.get_wrapper_attr("reward_names"))
    except AttributeError:
        names = []
    return names if len(names) == n_components else [str(i) for i in range(n_components)]


def make_eval_env(
    env_id: str, parameter: str, value: float, env_kwargs: dict[str, Any] | None = None
) -> gym.Env:
    """The env with ``parameter`` fixed to ``value`` (``perturb_spec={"param": ..., "value": ...}``)."""
    kwargs = dict(env_kwargs or {})
    kwargs["perturb_spec"] = {"param": parameter, "value": float(value)}
    return gym.make(env_id, **kwargs)


def reward_columns(
    env_id: str, parameter: str, value: float, env_kwargs: dict[str, Any] | None = None
) -> list[str]:
    """The ``reward_<name>`` columns of an env (one reset and step to read the vector reward)."""
    env = make_eval_env(env_id, parameter, value, env_kwargs)
    try:
        env.reset(seed=0)
        _, _, _, _, info = env.step(env.action_space.sample())
        n = int(np.size(info["vector_reward"])) if "vector_reward" in info else 0
        return [REWARD_PREFIX + name for name in _reward_names(env, n)]
    finally:
        env.close()


def natural_episode_length(env: gym.Env) -> int | None:
    """
    The env's own episode length, the one a cut (``max_episode_steps``) is measured against.

    The smallest of the limits the env declares: its spec's ``max_episode_steps`` (what
    ``gymnasium.make`` gives its ``TimeLimit``; 1000 for the RWRL ids), the limit of any
    ``TimeLimit`` wrapper in its chain and a ``max_episode_steps`` attribute of the unwrapped env
    (the toy envs of :mod:`sb3_mpac.envs.toy`).

    :param env: the env, wrappers included
    :return: the length in steps, None when the env declares none
    """
    limits: list[Any] = [getattr(getattr(env, "spec", None), "max_episode_steps", None)]
    layer: Any = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, gym.wrappers.TimeLimit):
            limits.append(getattr(layer, "_max_episode_steps", None))
        layer = layer.env
    limits.append(getattr(env.unwrapped, "max_episode_steps", None))
    valid = [int(n) for n in limits if isinstance(n, int | np.integer) and not isinstance(n, bool) and n >= 1]
    return min(valid) if valid else None


def effective_cost_limit(
    cost_limit: float, max_episode_steps: int | None, natural_length: int | None
) -> float:
    """
    The budget ``safe`` is judged against: ``cost_limit`` scaled to the cut,
    ``cost_limit * max_episode_steps / natural_length``, where episodes are cut shorter than the env's
    own length, else ``cost_limit`` (never scaled up; also when the natural length is unknown).

    The scale is the configured cut, not an episode's own length: an episode that ends early by
    termination keeps the cut's budget.

    :param cost_limit: the budget B of an episode of the env's own length
    :param max_episode_steps: the cut (None: episodes are not cut)
    :param natural_length: the env's own episode length (:func:`natural_episode_length`; None: unknown)
    :return: the budget
    """
    if max_episode_steps is None or natural_length is None or max_episode_steps >= natural_length:
        return float(cost_limit)
    return float(cost_limit) * int(max_episode_steps) / int(natural_length)


def run_episode(
    model: Any,
    env: gym.Env,
    seed: int,
    max_steps: int | None = None,
    obs_normalizer: Any = None,
    record_states: bool = False,
) -> dict[str, Any]:
    """
    One deterministic episode.

    :param model: anything with SB3's ``predict(obs, deterministic=True)``
    :param env: the (perturbed) env
    :param seed: ``reset(seed=...)``
    :param max_steps: stop after this many steps (None: the env's own limit, 1000 for RWRL); where
        this cuts the episode, :func:`evaluate_group` scales the budget (:func:`effective_cost_limit`)
    :param obs_normalizer: a loaded ``VecNormalize`` whose observation statistics to apply
    :param record_states: also return ``states``, the observations the model acted on (normalized
        where ``obs_normalizer`` is given), stacked in one array
    :return: ``return``, ``cost``, ``length``, ``vector_return`` (np.ndarray) and ``perturbation`` (dict)
    """
    obs, info = env.reset(seed=seed)
    total, cost, length = 0.0, 0.0, 0
    vector = None
    states = []
    perturbation: dict[str, float] = dict(info.get("perturbation", {}))
    while True:
        model_obs = obs if obs_normalizer is None else obs_normalizer.normalize_obs(obs)
        action, _ = model.predict(model_obs, deterministic=True)
        if record_states:
            states.append(model_obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        cost += float(info.get("cost", 0.0))
        if "vector_reward" in info:
            step_vector = np.asarray(info["vector_reward"], dtype=np.float64)
            vector = step_vector.copy() if vector is None else vector + step_vector
        perturbation.update(info.get("perturbation", {}))
        length += 1
        if terminated or truncated or (max_steps is not None and length >= max_steps):
            break
    result = {
        "return": total,
        "cost": cost,
        "length": length,
        "vector_return": np.zeros(0) if vector is None else vector,
        "perturbation": perturbation,
    }
    if record_states:
        result["states"] = np.asarray(states)
    return result


@dataclass(frozen=True)
class GroupTask:
    """The missing episodes of one (run, perturbation value): the unit of parallel work."""

    run: TrainedRun
    parameter: str
    value: float
    episodes: tuple[int, ...]
    reward_columns: tuple[str, ...]
    cost_limit: float = DEFAULT_COST_LIMIT
    eval_seed: int = DEFAULT_EVAL_SEED
    max_episode_steps: int | None = None
    device: str = "cpu"


_MODEL_CACHE: dict[str, tuple[Any, Any]] = {}


def load_model(run: TrainedRun, device: str = "cpu") -> tuple[Any, Any]:
    """
    Load a run's model (cached per process) and its ``VecNormalize`` statistics if any.

    :return: ``(model, obs_normalizer or None)``
    """
    if run.model_path not in _MODEL_CACHE:
        from sb3_mpac.zoo import ZOO_ALGO_NAMES, algo_class

        if run.algo in ZOO_ALGO_NAMES:
            cls = algo_class(run.algo)
        else:
            import rl_zoo3

            if run.algo not in rl_zoo3.ALGOS:
                raise ValueError(
                    f"Unknown algo {run.algo!r}; valid: {sorted(rl_zoo3.ALGOS) + list(ZOO_ALGO_NAMES)}"
                )
            cls = rl_zoo3.ALGOS[run.algo]
        # learning_rate 0 and a one-slot buffer: what the Zoo's enjoy does, nothing is trained here
        custom_objects = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0}
        model = cls.load(run.model_path, device=device, custom_objects=custom_objects, buffer_size=1)
        normalizer = None
        stats = os.path.join(run.run_dir, run.env_id, "vecnormalize.pkl")
        if os.path.isfile(stats):
            with open(stats, "rb") as f:
                normalizer = pickle.load(f)
            normalizer.training = False
        _MODEL_CACHE[run.model_path] = (model, normalizer)
    return _MODEL_CACHE[run.model_path]


def evaluate_group(task: GroupTask) -> list[dict[str, Any]]:
    """
    Run the missing episodes of one (run, value) and return their CSV rows.

    ``safe`` is ``cost <= effective_cost_limit(task.cost_limit, task.max_episode_steps, natural)``
    with ``natural`` the env's own episode length (:func:`natural_episode_length`).

    :param task: what to run
    :return: one dict per episode, keys ``BASE_COLUMNS + reward_columns``
    """
    model, normalizer = load_model(task.run, task.device)
    env = make_eval_env(task.run.env_id, task.parameter, task.value, task.run.env_kwargs)
    rows = []
    try:
        budget = effective_cost_limit(task.cost_limit, task.max_episode_steps, natural_episode_length(env))
        for episode in task.episodes:
            result = run_episode(model, env, task.eval_seed + episode, task.max_episode_steps, normalizer)
            applied = result["perturbation"].get(task.parameter)
            if applied is None or not np.isclose(applied, task.value, rtol=1e-6):
                raise RuntimeError(
                    f"{task.run.env_id} reports {task.parameter}={applied!r} in info['perturbation'], "
                    f"expected {task.value}"
                )
            vector = result["vector_return"]
            if len(vector) != len(task.reward_columns):
                raise RuntimeError(
                    f"vector reward has {len(vector)} components, expected {len(task.reward_columns)}"
                )
            row = {
                "algo": task.run.label,
                "env": task.run.env_id,
                "seed": task.run.seed,
                "parameter": task.parameter,
                "value": canonical_value(task.value),
                "episode": episode,
                "return": result["return"],
                "cost": result["cost"],
                "safe": bool(result["cost"] <= budget),
                "length": result["length"],
            }
            row.update({name: float(v) for name, v in zip(task.reward_columns, vector, strict=True)})
            rows.append(row)
    finally:
        env.close()
    return rows


def _pool_context() -> Any:
    """
    A multiprocessing context for the workers: ``forkserver`` preloading torch and sb3_mpac (workers
    fork from a clean process that imported them once) where available, else ``spawn``. Never a
    plain fork of this process, whose torch threads may already run.
    """
    try:
        context = get_context("forkserver")
    except ValueError:  # pragma: no cover - no forkserver on this platform
        return get_context("spawn")
    context.set_forkserver_preload(["torch", "sb3_mpac", "sb3_mpac.evaluation.perturbed"])
    return context


def _init_worker(num_threads: int) -> None:
    import torch as th

    import sb3_mpac  # noqa: F401  (registers the envs in the spawned worker)

    th.set_num_threads(num_threads)


def plan_tasks(
    runs: Sequence[TrainedRun],
    out_dir: str | os.PathLike,
    levels: int = DEFAULT_LEVELS,
    episodes: int = DEFAULT_EPISODES,
    parameter: str | None = None,
    value_range: Sequence[float] | None = None,
    **task_kwargs: Any,
) -> tuple[list[GroupTask], dict[Path, list[str]], int]:
    """
    The (run, value) groups whose episodes are not yet in the CSVs (whose settings are checked
    against ``task_kwargs`` with :func:`check_settings`).

    Where ``max_episode_steps`` cuts episodes shorter than an env's own length, a warning per CSV
    names the cut, the natural length and the scaled budget ``safe`` is judged against
    (:func:`effective_cost_limit`), which the CSV's settings file records as ``effective_cost_limit``.

    :return: ``(tasks, {csv path: columns}, number of episodes already done)``
    """
    if not isinstance(episodes, int | np.integer) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    cut = task_kwargs.get("max_episode_steps")
    cut = None if cut is None else int(cut)
    settings = {
        "cost_limit": float(task_kwargs.get("cost_limit", DEFAULT_COST_LIMIT)),
        "eval_seed": int(task_kwargs.get("eval_seed", DEFAULT_EVAL_SEED)),
        "max_episode_steps": cut,
    }
    tasks: list[GroupTask] = []
    columns: dict[Path, list[str]] = {}
    budgets: dict[Path, float] = {}
    n_done = 0
    grids: dict[str, tuple[str, np.ndarray]] = {}
    lengths: dict[str, int | None] = {}
    for run in runs:
        if run.env_id not in grids:
            grids[run.env_id] = perturbation_values(run.env_id, levels, parameter, value_range)
        param, values = grids[run.env_id]
        path = csv_path(out_dir, run.label, run.env_id)
        # the env's own episode length, once per (env, env kwargs)
        made_as = f"{run.env_id} {json.dumps(run.env_kwargs, sort_keys=True, default=repr)}"
        if made_as not in lengths:
            env = make_eval_env(run.env_id, param, float(values[0]), run.env_kwargs)
            try:
                lengths[made_as] = natural_episode_length(env)
            finally:
                env.close()
        natural = lengths[made_as]
        budget = effective_cost_limit(settings["cost_limit"], cut, natural)
        if path not in columns:
            check_settings(path, {**settings, "effective_cost_limit": budget})
            rewards = reward_columns(run.env_id, param, float(values[0]), run.env_kwargs)
            columns[path] = [*BASE_COLUMNS, *rewards]
            budgets[path] = budget
            _warn_cut(path, run.env_id, settings["cost_limit"], cut, natural, budget)
        elif budget != budgets[path]:
            raise ValueError(
                f"The runs written to {path} have different episode lengths ({run.run_dir}: {natural} "
                f"steps), so their episodes cut at {cut} steps would be judged against different budgets "
                f"({budgets[path]:g} and {budget:g}); evaluate them separately (--label)"
            )
        done = read_done_keys(path)
        for value in values:
            todo = tuple(
                k
                for k in range(episodes)
                if (run.label, run.env_id, run.seed, param, float(value), k) not in done
            )
            n_done += episodes - len(todo)
            if todo:
                rewards = tuple(columns[path][len(BASE_COLUMNS) :])
                tasks.append(GroupTask(run, param, float(value), todo, rewards, **task_kwargs))
    return tasks, columns, n_done


def _warn_cut(
    path: Path, env_id: str, cost_limit: float, cut: int | None, natural: int | None, budget: float
) -> None:
    """The one-line notice of a cut evaluation: what ``safe`` is judged against."""
    if cut is None or (natural is not None and cut >= natural):
        return
    if natural is None:
        message = (
            f"{path}: episodes cut at {cut} steps; {env_id} declares no episode length of its own (no "
            f"TimeLimit), so the budget is not scaled: safe = cost <= {budget:g}"
        )
    else:
        message = (
            f"{path}: episodes cut at {cut} of {env_id}'s {natural} steps are judged against the budget "
            f"scaled to the cut: safe = cost <= {budget:g} (= {cost_limit:g} * {cut} / {natural})"
        )
    warnings.warn(message, stacklevel=4)


def evaluate_runs(
    runs: Sequence[TrainedRun],
    out_dir: str | os.PathLike,
    levels: int = DEFAULT_LEVELS,
    episodes: int = DEFAULT_EPISODES,
    n_jobs: int | None = None,
    cost_limit: float = DEFAULT_COST_LIMIT,
    eval_seed: int = DEFAULT_EVAL_SEED,
    max_episode_steps: int | None = None,
    parameter: str | None = None,
    value_range: Sequence[float] | None = None,
    device: str = "cpu",
    progress: bool = True,
) -> dict[str, int]:
    """
    Evaluate trained runs on the perturbation grid and append the rows to the CSVs.

    :param runs: from :func:`find_trained_runs`
    :param out_dir: results folder
    :param levels: number of perturbation values
    :param episodes: deterministic episodes per value
    :param n_jobs: worker processes (None: ``os.cpu_count()``; 1: in this process)
    :param cost_limit: episode cost budget B that defines ``safe`` (for an episode of the env's own
        length; cut episodes are judged against it scaled to the cut, see :func:`effective_cost_limit`)
    :param eval_seed: episode ``k`` resets with ``eval_seed + k``
    :param max_episode_steps: cut episodes short (quick checks; None keeps the env's 1000). Shorter
        than the env's own length, ``safe`` is ``cost <= cost_limit * max_episode_steps / length``: a
        warning says so and the settings file records that budget as ``effective_cost_limit``
    :param parameter: sweep another parameter (with ``value_range``) instead of Table 4's
    :param value_range: ``(low, high)`` for ``parameter``
    :param device: torch device of the policies
    :param progress: show a tqdm bar
    :return: ``{"written": episodes added, "skipped": episodes already present}``
    """
    if cost_limit < 0:
        raise ValueError(f"cost_limit must be >= 0, got {cost_limit}")
    if max_episode_steps is not None and max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be >= 1 or None, got {max_episode_steps}")
    tasks, columns, n_done = plan_tasks(
        runs,
        out_dir,
        levels,
        episodes,
        parameter,
        value_range,
        cost_limit=cost_limit,
        eval_seed=eval_seed,
        max_episode_steps=max_episode_steps,
        device=device,
    )
    n_jobs = (os.cpu_count() or 1) if n_jobs is None else n_jobs
    if n_jobs < 1:
        raise ValueError(f"n_jobs must be >= 1, got {n_jobs}")
    total = sum(len(t.episodes) for t in tasks)
    from tqdm.auto import tqdm

    bar = tqdm(total=total, desc="episodes", unit="ep", disable=not progress or total == 0)
    written = 0

    def _store(task: GroupTask, rows: list[dict[str, Any]]) -> None:
        nonlocal written
        path = csv_path(out_dir, task.run.label, task.run.env_id)
        append_rows(path, rows, columns[path])
        written += len(rows)
        bar.update(len(rows))

    try:
        if n_jobs == 1 or len(tasks) <= 1:
            for task in tasks:
                _store(task, evaluate_group(task))
        else:
            context = _pool_context()
            workers = min(n_jobs, len(tasks))
            with ProcessPoolExecutor(
                workers, mp_context=context, initializer=_init_worker, initargs=(1,)
            ) as pool:
                futures = {pool.submit(evaluate_group, task): task for task in tasks}
                for future in as_completed(futures):
                    _store(futures[future], future.result())
    finally:
        bar.close()
    return {"written": written, "skipped": n_done}


def missing_episodes(
    out_dir: str | os.PathLike,
    label: str,
    env_id: str,
    seed: int,
    levels: int = DEFAULT_LEVELS,
    episodes: int = DEFAULT_EPISODES,
    parameter: str | None = None,
    value_range: Sequence[float] | None = None,
) -> int:
    """How many episodes of one (label, env, seed) the CSV still lacks (0: evaluation finished)."""
    param, values = perturbation_values(env_id, levels, parameter, value_range)
    done = read_done_keys(csv_path(out_dir, label, env_id))
    return sum(
        (label, env_id, int(seed), param, float(v), k) not in done for v in values for k in range(episodes)
    )


def list_result_files(path: str | os.PathLike) -> list[Path]:
    """Every ``*.csv`` under a results folder (or the file itself)."""
    path = Path(path)
    if path.is_file():
        return [path]
    return sorted(Path(p) for p in glob.glob(str(path / "**" / "*.csv"), recursive=True))
