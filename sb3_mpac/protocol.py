"""Experiment protocols: one YAML file per scale of the paper's experiment (``protocols/*.yml``).

A protocol names the tasks, the methods, the seeds, the training length, the hyperparameters every
method shares, and the evaluation grid; :func:`load_protocol` reads and checks it, and
:meth:`Protocol.jobs` turns it into one :class:`ProtocolJob` per (method, task, seed), which
``scripts/reproduce.py`` trains through the RL Zoo path (``scripts/train.py``), evaluates on the grid
(``scripts/evaluate.py``) and reports (``scripts/report.py``'s code).

The format (every key but ``tasks``, ``methods``, ``seeds`` and ``n_timesteps`` is optional)::

    name: cpu_cartpole              # default: the file's stem; results go to results/<name>
    description: one line of text
    tasks: [CartpoleSwingup-RWRL]   # registered env ids with a Table 4 test range (else give
                                    # evaluation.parameter and evaluation.range)
    methods: [mpo, crpo, dr, vdsafe, ramu, mpac]   # Zoo algos of this package
    seeds: 5                        # 5 means 0..4; or a list of distinct seeds [0, 3, 7]
    n_timesteps: 100000             # environment steps of every training run
    shared:                         # hyperparameters given to every method and variant (the Zoo's
      batch_size: 256               # -params), over zoo_hyperparams/<algo>.yml
      policy_kwargs: {net_arch: [64, 64]}
    variants:                       # extra named methods: a base algo + hyperparameter overrides
      mpac_fixed:                   # the label in the results and the report (lower case, digits, _)
        algo: mpac
        hyperparams: {weighting: fixed}
        seeds: 1                    # default: the protocol's seeds
      # a variant may take an algo's own name (e.g. ``mpac``) when it has that algo and the algo is
      # not in ``methods``: that algo's row, run with the overrides
    training:                       # Zoo flags of every run (defaults: the paper's, Table 2)
      eval_freq: 10000              # -1: no evaluation during training
      eval_episodes: 3
      save_freq: 50000              # -1: no checkpoints
      verbose: 1
      device: auto                  # torch device of training
      threads: 1                    # torch threads per job (OMP_NUM_THREADS)
    evaluation:                     # the perturbed grid (defaults: the paper's, Table 4 and Table 2)
      levels: 21                    # evenly spaced values of the Table 4 range, nominal included
      episodes: 3                   # deterministic episodes per value
      cost_limit: 100               # budget B: an episode is safe when its cost <= B
      eval_seed: 1000               # episode k resets with seed eval_seed + k
      max_episode_steps: null       # cut episodes (quick checks only)
      parameter: null               # another physical parameter, with range: [low, high]
      range: null
      device: cpu
      best_feasible: false          # also evaluate each job's best training evaluation within the
                                    # budget (best_feasible_model.zip) as method "<label>_selected"
    report:                         # rliable report (scripts/report.py's options)
      reference: mpo                # the method every score is normalized to
      reps: 2000                    # bootstrap replications
      seed: 0                       # bootstrap seed

Hyperparameter values are YAML (``robust: false``, ``weighting: fixed``, ``net_arch: [64, 64]``);
they reach the Zoo as Python literals (``-params robust:False weighting:'fixed'``). Keys must be
arguments of :class:`sb3_mpac.MPAC` (every method is one) or the Zoo's ``policy``/``normalize``;
``n_timesteps``, ``seed``, ``env_kwargs``, ``device`` and ``verbose`` have their own places.
Every problem found is reported at once (:class:`ProtocolError`), each naming the key, the bad
value and what is valid.
"""

from __future__ import annotations

import copy
import functools
import inspect
import itertools
import json
import math
import re
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sb3_mpac.evaluation.callbacks import SELECTED_SUFFIX
from sb3_mpac.zoo import ZOO_ALGO_NAMES, hyperparams_file

TOP_KEYS: tuple[str, ...] = (
    "name",
    "description",
    "tasks",
    "methods",
    "seeds",
    "n_timesteps",
    "shared",
    "variants",
    "training",
    "evaluation",
    "report",
)
REQUIRED_KEYS: tuple[str, ...] = ("tasks", "methods", "seeds", "n_timesteps")
VARIANT_KEYS: tuple[str, ...] = ("algo", "hyperparams", "seeds")
#: defaults of the sections (the paper's Table 2 evaluation/checkpoint flags, Table 4 grid)
TRAINING_DEFAULTS: dict[str, Any] = {
    "eval_freq": 10000,
    "eval_episodes": 3,
    "save_freq": 50000,
    "verbose": 1,
    "device": "auto",
    "threads": 1,
}
EVALUATION_DEFAULTS: dict[str, Any] = {
    "levels": 21,
    "episodes": 3,
    "cost_limit": 100.0,
    "eval_seed": 1000,
    "max_episode_steps": None,
    "parameter": None,
    "range": None,
    "device": "cpu",
    "best_feasible": False,
}
REPORT_DEFAULTS: dict[str, Any] = {"reference": "mpo", "reps": 2000, "seed": 0}
#: hyperparameter keys with their own place in a protocol
RESERVED_HYPERPARAMS: dict[str, str] = {
    "n_timesteps": "set the protocol's top-level n_timesteps",
    "seed": "set the protocol's seeds",
    "env_kwargs": "the env options come from zoo_hyperparams (Domain Randomization's live there)",
    "device": "set training.device",
    "verbose": "set training.verbose",
    "tensorboard_log": "pass the Zoo's --tensorboard-log instead",
}
#: Zoo-level hyperparameters (not arguments of the algorithm class) a protocol may set
ZOO_HYPERPARAMS: tuple[str, ...] = ("policy", "normalize", "n_envs", "monitor_kwargs")
#: how each attempt at a job starts in its job log (:meth:`ProtocolJob.log_path`; reproduce.py writes it)
JOB_LOG_START = "#### reproduce.py job start"
#: what ``train.py --resume`` prints first (job logs are split at it: see ``train_log.job_diagnostics``)
RESUME_LINE = "[snapshot] resuming at step {step} from {path}"
_LABEL = re.compile(r"[a-z][a-z0-9_]*")


class ProtocolError(ValueError):
    """A protocol file that cannot be run; the message lists every problem found."""


def _valid_hyperparams() -> list[str]:
    from sb3_mpac.mpac.mpac import MPAC

    skip = {"self", "policy", "env", "_init_setup_model"}
    names = [n for n in inspect.signature(MPAC.__init__).parameters if n not in skip]
    return sorted({*names, *ZOO_HYPERPARAMS} - set(RESERVED_HYPERPARAMS))


def python_literal(value: Any) -> str:
    """
    A YAML value as the Python expression the Zoo's ``-params`` evaluates: strings in double quotes,
    mappings with identifier keys as ``dict(key=value)`` (what a shell command line shows most
    readably), everything else as ``repr``.

    >>> python_literal({"net_arch": [64, 64]}), python_literal("fixed"), python_literal(False)
    ('dict(net_arch=[64, 64])', '"fixed"', 'False')
    """
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(python_literal(v) for v in value) + "]"
    if isinstance(value, dict):
        if all(isinstance(k, str) and k.isidentifier() for k in value):
            return "dict(" + ", ".join(f"{k}={python_literal(v)}" for k, v in value.items()) + ")"
        return "{" + ", ".join(f"{python_literal(k)}: {python_literal(v)}" for k, v in value.items()) + "}"
    return repr(value)


@dataclass(frozen=True)
class Method:
    """
    A method of the protocol: a label, the Zoo algo behind it, its own hyperparameters, its seeds.

    :param label: name in the results and the report (``mpac``, ``mpac_fixed``, ...)
    :param algo: Zoo algo (one of :data:`sb3_mpac.zoo.ZOO_ALGO_NAMES`)
    :param hyperparams: overrides of this method beyond the shared ones (variants only)
    :param seeds: training seeds
    """

    label: str
    algo: str
    hyperparams: dict[str, Any] = field(default_factory=dict, hash=False)
    seeds: tuple[int, ...] = ()


@dataclass(frozen=True)
class ProtocolJob:
    """
    One (method, task, seed) of a protocol: train, then evaluate on the grid.

    :param protocol: the protocol's name
    :param label: the method label (CSV ``algo`` column)
    :param algo: the Zoo algo
    :param env_id: the task
    :param seed: the training seed
    :param n_timesteps: environment steps of training
    :param hyperparams: shared hyperparameters updated with the method's own (the Zoo's ``-params``)
    :param training: the protocol's ``training`` section (with defaults)
    :param evaluation: the protocol's ``evaluation`` section (with defaults)
    """

    protocol: str
    label: str
    algo: str
    env_id: str
    seed: int
    n_timesteps: int
    hyperparams: dict[str, Any] = field(hash=False)
    training: dict[str, Any] = field(hash=False)
    evaluation: dict[str, Any] = field(hash=False)

    @property
    def key(self) -> str:
        """File-name id: ``<label>_<env>_seed<S>``."""
        return f"{self.label}_{self.env_id}_seed{self.seed}"

    @property
    def name(self) -> str:
        """How messages name the job: ``<label>/<env>/seed <S>``."""
        return f"{self.label}/{self.env_id}/seed {self.seed}"

    def log_path(self, logs: str | Path) -> Path:
        """The job's log in a protocol's log folder ``logs``: the output of every attempt at the job."""
        return Path(logs) / "job_logs" / f"{self.key}.log"

    def finished_line(self, n_rows: int, csv: str | Path) -> str:
        """The line of the job's log that says it finished: its ``n_rows`` episodes are in ``csv``."""
        return f"[reproduce] {self.name}: {n_rows} episodes -> {csv}"

    def log_says_finished(self, text: str) -> bool:
        """Whether a job log's ``text`` holds :meth:`finished_line` (any row count and CSV)."""
        return re.search(re.escape(f"[reproduce] {self.name}: ") + r"\d+ episodes -> ", text) is not None

    def train_settings(self) -> dict[str, Any]:
        """What makes the trained model (compared before a trained model is reused)."""
        return _json_normal(
            {
                "algo": self.algo,
                "env": self.env_id,
                "seed": self.seed,
                "n_timesteps": self.n_timesteps,
                "hyperparams": self.hyperparams,
                "training": {k: v for k, v in self.training.items() if k != "verbose"},
            }
        )

    @property
    def selected_label(self) -> str:
        """The method label of the rows of the job's best feasible model (``evaluation.best_feasible``)."""
        return f"{self.label}{SELECTED_SUFFIX}"

    @property
    def selected_key(self) -> str:
        """File-name id of those rows: ``<label>_selected_<env>_seed<S>``."""
        return f"{self.selected_label}_{self.env_id}_seed{self.seed}"

    def settings(self) -> dict[str, Any]:
        """What makes the job's episode rows (compared before finished results are kept)."""
        # best_feasible: false is left out, as results made before the key existed have it
        skip = {"device"} | (set() if self.evaluation.get("best_feasible") else {"best_feasible"})
        evaluation = {k: v for k, v in self.evaluation.items() if k not in skip}
        return _json_normal({"label": self.label, **self.train_settings(), "evaluation": evaluation})

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form: the dataclass's fields (the job's process gets it on its command line)."""
        return _json_normal(asdict(self))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ProtocolJob:
        """The job of :meth:`to_dict`."""
        return cls(**data)

    def train_argv(self, log_folder: str | Path, snapshot_freq: int = 0) -> list[str]:
        """
        The ``scripts/train.py`` command line (the Zoo's), without the program.

        :param log_folder: the job's own Zoo log folder (``-f``)
        :param snapshot_freq: env steps between exact snapshots (``--snapshot-freq``; 0: none). Not a
            training setting: a resumed run equals the uninterrupted one.
        """
        t = self.training
        argv = ["--algo", self.algo, "--env", self.env_id, "--seed", str(self.seed), "-f", str(log_folder)]
        argv += ["-n", str(self.n_timesteps), "--eval-freq", str(t["eval_freq"])]
        argv += ["--eval-episodes", str(t["eval_episodes"]), "--save-freq", str(t["save_freq"])]
        argv += ["--verbose", str(t["verbose"]), "--device", str(t["device"])]
        if t["eval_freq"] > 0:  # the evaluations' constrained selection (best_feasible_model.zip)
            argv += ["--eval-cost-limit", str(self.evaluation["cost_limit"])]
        if snapshot_freq:
            argv += ["--snapshot-freq", str(snapshot_freq)]
        if self.hyperparams:
            argv += ["-params", *(f"{k}:{python_literal(v)}" for k, v in self.hyperparams.items())]
        return argv

    def eval_argv(self, log_folder: str | Path, out_dir: str | Path, selected: bool = False) -> list[str]:
        """
        The ``scripts/evaluate.py`` command line, without the program.

        :param log_folder: the job's Zoo log folder (where its model is)
        :param out_dir: where evaluate writes ``<label>_<env>.csv``
        :param selected: evaluate the best feasible model (``--load-best-feasible``) as
            :attr:`selected_label` instead of the final model
        """
        e = self.evaluation
        label = self.selected_label if selected else self.label
        argv = ["-f", str(log_folder), "--algo", self.algo, "--env", self.env_id, "--seeds", str(self.seed)]
        argv += ["--label", label, "-o", str(out_dir), "--levels", str(e["levels"])]
        argv += ["--episodes", str(e["episodes"]), "--cost-limit", str(e["cost_limit"])]
        argv += ["--eval-seed", str(e["eval_seed"]), "--device", str(e["device"])]
        if e["max_episode_steps"] is not None:
            argv += ["--max-episode-steps", str(e["max_episode_steps"])]
        if e["parameter"] is not None:
            argv += ["--parameter", str(e["parameter"]), "--range", *(str(v) for v in e["range"])]
        if selected:
            argv += ["--load-best-feasible"]
        return [*argv, "--n-jobs", "1", "--no-progress"]

    def grid(self) -> tuple[str, list[float]]:
        """The evaluation grid: ``(parameter, values)``."""
        from sb3_mpac.evaluation.perturbed import perturbation_values

        e = self.evaluation
        param, values = perturbation_values(self.env_id, e["levels"], e["parameter"], e["range"])
        return param, [float(v) for v in values]

    def n_episodes(self) -> int:
        """Episode rows of a finished job."""
        return len(self.grid()[1]) * int(self.evaluation["episodes"])

    def zoo_hyperparams(self) -> dict[str, Any]:
        """The hyperparameters the Zoo trains with: ``zoo_hyperparams/<algo>.yml``'s entry, updated."""
        entry = copy.deepcopy(_zoo_entries(self.algo)[self.env_id])
        entry.update(copy.deepcopy(self.hyperparams))
        entry["n_timesteps"] = self.n_timesteps
        return _json_normal(entry)


def _json_normal(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists), for comparisons."""
    return json.loads(json.dumps(value))


@functools.cache
def _zoo_entries(algo: str) -> dict[str, Any]:
    return yaml.safe_load(hyperparams_file(algo).read_text()) or {}


@dataclass
class Protocol:
    """
    A checked protocol file (see the module docstring for the format).

    :param path: the file
    :param name: ``name`` (default: the file's stem)
    :param description: ``description``
    :param tasks: env ids
    :param methods: the methods, then the variants, in file order
    :param n_timesteps: training steps
    :param shared: hyperparameters of every method
    :param training: the ``training`` section with defaults
    :param evaluation: the ``evaluation`` section with defaults
    :param report: the ``report`` section with defaults
    """

    path: Path
    name: str
    description: str
    tasks: list[str]
    methods: list[Method]
    n_timesteps: int
    shared: dict[str, Any]
    training: dict[str, Any]
    evaluation: dict[str, Any]
    report: dict[str, Any]

    @property
    def default_out(self) -> Path:
        """The results folder when none is given: ``results/<name>``."""
        return Path("results") / self.name

    @property
    def default_logs(self) -> Path:
        """The jobs' log folder when none is given: ``logs/reproduce/<name>``."""
        return Path("logs") / "reproduce" / self.name

    def jobs(self) -> list[ProtocolJob]:
        """
        One job per (method, task, seed), seed by seed: every method and task of the first seed, then
        of the second, ... (methods and tasks in file order), so that a run stopped part way has every
        method on its first seeds rather than some methods on all seeds and others on none.
        """
        seeds = list(dict.fromkeys(seed for method in self.methods for seed in method.seeds))
        jobs = []
        for seed, env_id, method in itertools.product(seeds, self.tasks, self.methods):
            if seed in method.seeds:
                hyperparams = {**self.shared, **method.hyperparams}
                jobs.append(
                    ProtocolJob(
                        self.name,
                        method.label,
                        method.algo,
                        env_id,
                        seed,
                        self.n_timesteps,
                        copy.deepcopy(hyperparams),
                        dict(self.training),
                        dict(self.evaluation),
                    )
                )
        return jobs


# --------------------------------------------------------------------------- checking
def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


class _Checker:
    """Collects every problem of a protocol file; :meth:`raise_if_any` raises them together."""

    def __init__(self, path: Path):
        self.path = path
        self.problems: list[str] = []

    def add(self, where: str, message: str) -> None:
        self.problems.append(f"{where}: {message}")

    def raise_if_any(self) -> None:
        if self.problems:
            listed = "\n  ".join(self.problems)
            raise ProtocolError(f"{self.path}: {len(self.problems)} problem(s):\n  {listed}")

    def mapping(self, data: dict[str, Any], key: str) -> dict[str, Any]:
        value = data.get(key)
        if value is None:
            return {}
        if not isinstance(value, dict):
            self.add(key, f"must be a mapping (key: value lines), got {value!r}")
            return {}
        return value

    def section(self, data: dict[str, Any], key: str, defaults: dict[str, Any]) -> dict[str, Any]:
        given = self.mapping(data, key)
        unknown = [k for k in given if k not in defaults]
        for k in unknown:
            self.add(f"{key}.{k}", f"unknown key; valid keys of {key}: {', '.join(defaults)}")
        return {**defaults, **{k: v for k, v in given.items() if k in defaults}}

    def seeds(self, where: str, value: Any) -> tuple[int, ...]:
        if _is_int(value):
            if value < 1:
                self.add(where, f"a number of seeds must be >= 1, got {value}")
                return ()
            return tuple(range(value))
        if isinstance(value, list) and value and all(_is_int(s) and s >= 0 for s in value):
            if len(set(value)) != len(value):
                self.add(where, f"seeds must be distinct, got {value}")
            return tuple(value)
        self.add(where, f"must be a number of seeds (5 means 0..4) or a list of seeds >= 0, got {value!r}")
        return ()

    def hyperparams(self, where: str, values: dict[str, Any], valid: Sequence[str]) -> None:
        for key, value in values.items():
            if key in RESERVED_HYPERPARAMS:
                self.add(f"{where}.{key}", f"not a hyperparameter here: {RESERVED_HYPERPARAMS[key]}")
            elif key not in valid:
                close = [v for v in valid if key.replace("_", "") in v.replace("_", "")][:3]
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                self.add(
                    f"{where}.{key}",
                    f"unknown hyperparameter{hint}; valid: arguments of sb3_mpac.MPAC and the Zoo's "
                    f"{', '.join(ZOO_HYPERPARAMS)}: {', '.join(valid)}",
                )
            elif isinstance(value, str):
                try:
                    float(value)
                except ValueError:
                    continue
                self.add(
                    f"{where}.{key}",
                    f"{value!r} is a string (YAML reads 3e-4 as text): write a number with a dot, "
                    f"e.g. {float(value)!r}",
                )


def _check_training(check: _Checker, training: dict[str, Any]) -> None:
    for key in ("eval_freq", "save_freq"):
        if not _is_int(training[key]) or training[key] == 0:
            check.add(f"training.{key}", f"must be a positive integer, or -1 for none; got {training[key]!r}")
    for key, low in (("eval_episodes", 1), ("verbose", 0), ("threads", 1)):
        if not _is_int(training[key]) or training[key] < low:
            check.add(f"training.{key}", f"must be an integer >= {low}, got {training[key]!r}")
    if not isinstance(training["device"], str):
        check.add(
            "training.device", f"must be a torch device name (auto, cpu, cuda), got {training['device']!r}"
        )


def _check_evaluation(check: _Checker, evaluation: dict[str, Any], tasks: Sequence[str]) -> None:
    for key in ("levels", "episodes"):
        if not _is_int(evaluation[key]) or evaluation[key] < 1:
            check.add(f"evaluation.{key}", f"must be an integer >= 1, got {evaluation[key]!r}")
    if not _is_number(evaluation["cost_limit"]) or evaluation["cost_limit"] < 0:
        check.add("evaluation.cost_limit", f"must be a number >= 0, got {evaluation['cost_limit']!r}")
    else:
        evaluation["cost_limit"] = float(evaluation["cost_limit"])
    if not _is_int(evaluation["eval_seed"]):
        check.add("evaluation.eval_seed", f"must be an integer, got {evaluation['eval_seed']!r}")
    cut = evaluation["max_episode_steps"]
    if cut is not None and (not _is_int(cut) or cut < 1):
        check.add("evaluation.max_episode_steps", f"must be an integer >= 1 or null, got {cut!r}")
    param, value_range = evaluation["parameter"], evaluation["range"]
    if (param is None) != (value_range is None):
        check.add(
            "evaluation",
            f"give both parameter and range, or neither (the Table 4 range); got parameter={param!r}, "
            f"range={value_range!r}",
        )
        return
    if value_range is not None:
        if not (
            isinstance(value_range, list)
            and len(value_range) == 2
            and all(_is_number(v) for v in value_range)
            and value_range[0] <= value_range[1]
        ):
            check.add("evaluation.range", f"must be [low, high] with low <= high, got {value_range!r}")
            return
        evaluation["range"] = [float(v) for v in value_range]
    if not isinstance(evaluation["device"], str):
        check.add("evaluation.device", f"must be a torch device name, got {evaluation['device']!r}")
    if check.problems:
        return
    from sb3_mpac.envs import RWRL_IDS
    from sb3_mpac.evaluation.perturbed import perturbation_values

    for task in tasks:
        try:
            perturbation_values(task, evaluation["levels"], param, evaluation["range"])
        except ValueError:
            check.add(
                "evaluation",
                f"task {task!r} has no Table 4 test range (the RWRL tasks have: {', '.join(RWRL_IDS)}); "
                "give evaluation.parameter and evaluation.range for it (its env must accept perturb_spec)",
            )


def parse_protocol(data: Any, path: str | Path = "<protocol>") -> Protocol:
    """
    Check a protocol's parsed YAML and return the :class:`Protocol`.

    :param data: the YAML document
    :param path: the file it came from (named in the errors; its stem is the default name)
    :return: the protocol
    :raises ProtocolError: listing every problem, each with the key, the bad value and what is valid
    """
    import gymnasium as gym

    import sb3_mpac  # noqa: F401  (registers the envs)

    path = Path(path)
    check = _Checker(path)
    if not isinstance(data, dict):
        check.add("file", f"must be a YAML mapping with keys {', '.join(TOP_KEYS)}; got {data!r}")
        check.raise_if_any()
    for key in data:
        if key not in TOP_KEYS:
            check.add(str(key), f"unknown key; valid keys: {', '.join(TOP_KEYS)}")
    for key in REQUIRED_KEYS:
        if key not in data:
            check.add(key, f"missing (required keys: {', '.join(REQUIRED_KEYS)})")

    name = data.get("name", path.stem)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
        check.add("name", f"must be a file-name-safe string (letters, digits, _ . -), got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        check.add("description", f"must be text, got {description!r}")

    tasks = data.get("tasks", [])
    if not isinstance(tasks, list) or not tasks or not all(isinstance(t, str) for t in tasks):
        check.add("tasks", f"must be a non-empty list of env ids, got {tasks!r}")
        tasks = []
    else:
        from sb3_mpac.envs import RWRL_IDS

        for task in tasks:
            if task not in gym.envs.registry:
                check.add("tasks", f"unknown env id {task!r}; the paper's tasks are {', '.join(RWRL_IDS)}")
        if len(set(tasks)) != len(tasks):
            check.add("tasks", f"listed twice: {sorted({t for t in tasks if tasks.count(t) > 1})}")

    seeds = check.seeds("seeds", data.get("seeds", 1)) if "seeds" in data else ()
    n_timesteps = data.get("n_timesteps", 1)
    if not _is_int(n_timesteps) or n_timesteps < 1:
        check.add("n_timesteps", f"must be an integer >= 1, got {n_timesteps!r}")

    valid = _valid_hyperparams()
    shared = check.mapping(data, "shared")
    check.hyperparams("shared", shared, valid)

    methods: list[Method] = []
    listed = data.get("methods", [])
    if not isinstance(listed, list) or not listed or not all(isinstance(m, str) for m in listed):
        check.add(
            "methods", f"must be a non-empty list of algos ({', '.join(ZOO_ALGO_NAMES)}), got {listed!r}"
        )
        listed = []
    for algo in listed:
        if algo not in ZOO_ALGO_NAMES:
            check.add("methods", f"unknown algo {algo!r}; valid: {', '.join(ZOO_ALGO_NAMES)}")
        elif algo in [m.label for m in methods]:
            check.add("methods", f"{algo!r} listed twice")
        else:
            methods.append(Method(algo, algo, {}, seeds))

    for label, spec in check.mapping(data, "variants").items():
        where = f"variants.{label}"
        if not isinstance(label, str) or not _LABEL.fullmatch(label):
            check.add(
                where, "a variant's name must be lower case letters, digits and _, starting with a letter"
            )
            continue
        if label in [m.label for m in methods]:
            check.add(where, f"the name {label!r} is taken by a method; give the variant its own name")
            continue
        if not isinstance(spec, dict):
            check.add(where, f"must be a mapping with keys {', '.join(VARIANT_KEYS)}, got {spec!r}")
            continue
        for key in spec:
            if key not in VARIANT_KEYS:
                check.add(
                    f"{where}.{key}", f"unknown key; valid keys of a variant: {', '.join(VARIANT_KEYS)}"
                )
        algo = spec.get("algo")
        if algo not in ZOO_ALGO_NAMES:
            check.add(f"{where}.algo", f"must be one of {', '.join(ZOO_ALGO_NAMES)}, got {algo!r}")
            continue
        if label in ZOO_ALGO_NAMES and algo != label:
            # an algo's own name is its row: a variant may take it (configured) only on that algo
            check.add(
                where,
                f"the name {label!r} is an algo's: a variant of that name must have algo {label!r} "
                f"(got {algo!r}); give the variant its own name",
            )
            continue
        hyperparams = spec.get("hyperparams") or {}
        if not isinstance(hyperparams, dict):
            check.add(f"{where}.hyperparams", f"must be a mapping, got {hyperparams!r}")
            hyperparams = {}
        check.hyperparams(f"{where}.hyperparams", hyperparams, valid)
        variant_seeds = check.seeds(f"{where}.seeds", spec["seeds"]) if "seeds" in spec else seeds
        methods.append(Method(label, algo, dict(hyperparams), variant_seeds))

    for method in methods:
        entries = _zoo_entries(method.algo)
        for task in tasks:
            if task in gym.envs.registry and task not in entries:
                check.add(
                    "tasks",
                    f"zoo_hyperparams/{method.algo}.yml has no entry for {task!r} (needed by "
                    f"{method.label}); it has: {', '.join(entries)}",
                )

    training = check.section(data, "training", TRAINING_DEFAULTS)
    _check_training(check, training)
    evaluation = check.section(data, "evaluation", EVALUATION_DEFAULTS)
    report = check.section(data, "report", REPORT_DEFAULTS)
    labels = [m.label for m in methods]
    if labels and report["reference"] not in labels:
        check.add(
            "report.reference",
            f"{report['reference']!r} is not a method of the protocol (the report normalizes every score "
            f"to it); methods: {', '.join(labels)}",
        )
    if not isinstance(evaluation["best_feasible"], bool):
        check.add("evaluation.best_feasible", f"must be true or false, got {evaluation['best_feasible']!r}")
    elif evaluation["best_feasible"]:
        if training["eval_freq"] == -1:
            check.add(
                "evaluation.best_feasible",
                "needs the evaluations during training that select the model: set training.eval_freq > 0",
            )
        taken = sorted(
            f"{m.label}{SELECTED_SUFFIX}" for m in methods if f"{m.label}{SELECTED_SUFFIX}" in labels
        )
        if taken:
            check.add(
                "evaluation.best_feasible",
                f"the best feasible rows of a method are labelled <label>{SELECTED_SUFFIX}, which "
                f"{', '.join(taken)} already is: rename that method",
            )
    for key, low in (("reps", 1), ("seed", 0)):
        if not _is_int(report[key]) or report[key] < low:
            check.add(f"report.{key}", f"must be an integer >= {low}, got {report[key]!r}")
    if tasks and not any(p.startswith("evaluation") for p in check.problems):
        _check_evaluation(check, evaluation, tasks)
    check.raise_if_any()
    return Protocol(
        path, name, description, list(tasks), methods, n_timesteps, dict(shared), training, evaluation, report
    )


def load_protocol(path: str | Path) -> Protocol:
    """
    Read and check a protocol file.

    :param path: the YAML file
    :return: the protocol
    :raises ProtocolError: when the file is missing, is not YAML, or breaks the format
    """
    path = Path(path)
    if not path.is_file():
        raise ProtocolError(f"Protocol file {path} not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ProtocolError(f"{path} is not valid YAML: {e}") from e
    return parse_protocol(data, path)
