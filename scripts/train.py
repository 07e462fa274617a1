"""Train with the RL Baselines3 Zoo, with sb3_mpac's algorithms and environments added.

Example::

    python scripts/train.py --algo mpac --env WalkerWalk-RWRL
    python scripts/train.py --algo dr --env CartpoleSwingup-RWRL --seed 3 -n 100000 --progress

This is ``rl_zoo3.train`` itself (every Zoo flag works: ``-n``, ``--seed``, ``-f``,
``--eval-freq``, ``-params``, ``--save-freq``, ``--device``, ``--progress``,
``--tensorboard-log``, ...; output in the Zoo's layout ``logs/<algo>/<env>_<n>/``) after
three additions:

- ``--algo`` also accepts ``mpac``, ``mpo``, ``crpo``, ``vdsafe``, ``ramu`` and ``dr``
  (Domain Randomization: ``MPO`` on the env with the uniform perturbation of its test
  parameter over RAMU's training range, set by ``env_kwargs`` in ``zoo_hyperparams/dr.yml``;
  note that ``--env-kwargs`` replaces the YAML's ``env_kwargs`` as a whole, as in the Zoo);
- for those algos the hyperparameters come from ``zoo_hyperparams/<algo>.yml`` unless
  ``-conf`` is given, and the Zoo's evaluation/checkpoint defaults become the paper's
  (Table 2: ``--eval-freq 10000 --eval-episodes 3 --save-freq 50000``) unless given;
- ``--gym-packages sb3_mpac`` is added (registers the RWRL ids; kept in ``args.yml``).

What a run writes beyond the Zoo's: ``monitor.csv`` has the columns ``episode_cost`` and
``episode_violations_<constraint>`` (steps with that constraint violated) for the sb3_mpac envs;
the evaluations log ``eval/mean_cost`` beside ``eval/mean_reward`` and ``evaluations.npz`` holds
``costs`` beside ``results`` (:class:`sb3_mpac.evaluation.callbacks.CostEvalCallback`);
``--tensorboard-log DIR`` works once ``tensorboard`` is installed (the ``zoo`` extra has it).

Quick tries on the toy tasks ``SafePointMass-v0`` and ``PointMass-v0`` (entries in every
``zoo_hyperparams`` file; seconds to minutes)::

    python scripts/train.py --algo mpac --env SafePointMass-v0
    python scripts/train.py --algo mpo --env PointMass-v0

Constrained selection: the evaluations also keep ``best_feasible_model.zip``, the model of the
evaluation with the highest mean return among those whose mean episode cost is within
``--eval-cost-limit B`` (default: the run's ``cost_limit`` hyperparameter, 100, the RWRL budget, for a
method without one; while none is within B, the one with the lowest cost),
beside the Zoo's ``best_model.zip`` (highest return at any cost); ``scripts/evaluate.py
--load-best-feasible`` evaluates it.

Exact resumption: ``--snapshot-freq N`` writes ``<run folder>/snapshot.pkl`` every N env steps
(everything the rest of the run depends on, random states included; removed when the run
finishes), and ``python scripts/train.py --resume <run folder>/snapshot.pkl`` finishes a run killed
after a snapshot, with the same result as if it had not been interrupted
(:mod:`sb3_mpac.common.snapshot`).

The Zoo evaluates every ``-params`` / ``--env-kwargs`` value as Python, so a string needs Python
quotes inside the shell's: ``-params reward_risks:"'cvar_0.5'"``; an unquoted one is refused here
with that hint. A run that fails before it saved anything (no model, checkpoint, evaluation or
finished episode) has its run folder removed, so ``enjoy.py`` does not take it for the latest run.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from sb3_mpac.common.arguments import HyperparameterError
from sb3_mpac.common.buffers import IncompatibleBufferError
from sb3_mpac.zoo import find_flag, flag_value, has_flag

#: Table 2 defaults applied to sb3_mpac algos when the flag is not on the command line
PAPER_DEFAULTS: tuple[tuple[tuple[str, ...], str], ...] = (
    (("--eval-freq",), "10000"),
    (("--eval-episodes",), "3"),
    (("--save-freq",), "50000"),
)


def check_env_id(env_id: str) -> None:
    """Raise ``ValueError`` naming the valid ids when ``env_id`` is not registered."""
    import gymnasium as gym

    from sb3_mpac.envs import RWRL_IDS

    if env_id not in gym.envs.registry:
        raise ValueError(
            f"Unknown env {env_id!r}: the paper's envs are {', '.join(RWRL_IDS)} (another registered "
            "Gymnasium id works with hyperparameters for it: see -conf)"
        )


def check_hyperparams(path: Path, env_id: str) -> None:
    """Raise ``ValueError`` when the YAML file ``path`` has no entry for ``env_id`` (the Zoo would)."""
    import yaml

    entries = list(yaml.safe_load(path.read_text()) or {})
    if env_id not in entries:
        raise ValueError(
            f"{path} has hyperparameters for {', '.join(entries)}, not for {env_id!r}: add an entry "
            f"for it there, or pass your own file with -conf (same format)"
        )


def zoo_argv(argv: list[str], with_paper_defaults: bool = True) -> list[str]:
    """
    The Zoo command line for ``argv``: adds ``-conf``, ``--gym-packages`` and the Table 2
    evaluation/checkpoint defaults for sb3_mpac algos (never overriding what is given).

    :param argv: command line without the program name
    :param with_paper_defaults: add the Table 2 ``--eval-freq/--eval-episodes/--save-freq``
    :return: the command line for ``rl_zoo3.train.train``
    """
    from sb3_mpac.zoo import ZOO_ALGO_NAMES, hyperparams_file

    argv = list(argv)
    algo = flag_value(argv, ("--algo",))
    env_id = flag_value(argv, ("--env",))
    if env_id is not None:
        check_env_id(env_id)
    if algo in ZOO_ALGO_NAMES:
        if not has_flag(argv, ("-conf", "--conf-file")):
            path = hyperparams_file(algo)
            if env_id is not None:
                check_hyperparams(path, env_id)
            argv += ["-conf", str(path)]
        if with_paper_defaults:
            for names, value in PAPER_DEFAULTS:
                if not has_flag(argv, names):
                    argv += [names[0], value]
    if not has_flag(argv, ("--gym-packages",)):
        argv += ["--gym-packages", "sb3_mpac"]
    return argv


#: the Zoo's flags whose ``key:value`` items it evaluates as Python (``rl_zoo3.utils.StoreDict``)
DICT_FLAGS: tuple[str, ...] = ("-params", "--hyperparams", "--env-kwargs", "--eval-env-kwargs")
_NEGATIVE_NUMBER = re.compile(r"^-\d+$|^-\d*\.\d+$")  # argparse's: such args are values, not flags


def dict_items(argv: list[str]) -> list[tuple[str, str]]:
    """The ``(flag, "key:value")`` items given to the flags of :data:`DICT_FLAGS` in ``argv``."""
    items: list[tuple[str, str]] = []
    flag = None
    for arg in argv:
        name, sep, value = arg.partition("=")
        if name in DICT_FLAGS:
            flag = name
            if sep:
                items.append((flag, value))
        elif arg.startswith("-") and not _NEGATIVE_NUMBER.match(arg):
            flag = None
        elif flag is not None:
            items.append((flag, arg))
    return items


def check_dict_values(argv: list[str]) -> None:
    """
    Raise ``ValueError`` for a ``key:value`` item of :data:`DICT_FLAGS` whose value the Zoo cannot
    evaluate (it runs ``eval(value)``): the message says how to quote a string.

    :param argv: command line without the program name
    """
    import rl_zoo3.utils

    for flag, item in dict_items(argv):
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"{flag} {item!r}: expected key:value items, e.g. {flag} batch_size:64")
        try:
            eval(value, dict(vars(rl_zoo3.utils)))  # the namespace StoreDict evaluates in
        except Exception as e:
            example = value.strip("'\"") or "text"
            raise ValueError(
                f"{flag} {item}: the Zoo evaluates each value as Python, and {value!r} fails there "
                f"({type(e).__name__}: {e}); to pass a string, put Python quotes inside the shell's: "
                f"{key}:\"'{example}'\" (e.g. -params reward_risks:\"'cvar_0.5'\")"
            ) from None


def pop_flag(argv: list[str], name: str) -> str | None:
    """Remove ``name VALUE`` (or ``name=VALUE``) from ``argv`` and return the value (``None`` if absent)."""
    found = find_flag(argv, (name,))
    if found is None:
        return None
    i, entries, value = found
    if value is None:
        raise ValueError(f"{name} needs a value")
    del argv[i : i + entries]
    return value


def snapshot_freq(value: str | None) -> int:
    """``--snapshot-freq``'s value: env steps between snapshots (0 or absent: none)."""
    if value is None:
        return 0
    try:
        freq = int(value)
    except ValueError:
        freq = -1
    if freq < 0:
        raise ValueError(f"--snapshot-freq {value!r}: expected a number of env steps >= 0 (0: no snapshots)")
    return freq


def eval_cost_limit(value: str | None) -> float | None:
    """``--eval-cost-limit``'s value: the budget B of the constrained selection (``None`` when not given:
    the run's ``cost_limit`` hyperparameter, see :func:`sb3_mpac.zoo.selection_budget`)."""
    from sb3_mpac.evaluation.callbacks import check_cost_limit

    if value is None:
        return None
    try:
        limit = check_cost_limit(float(value))
    except ValueError:
        limit = None
    if limit is None:
        raise ValueError(
            f"--eval-cost-limit {value!r}: expected a finite number >= 0 (the budget B of an episode)"
        )
    return limit


def resume(path: str) -> int:
    """Finish the run whose snapshot is ``path`` (``--resume``) and save it as the Zoo would have."""
    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.common.snapshot import load_snapshot
    from sb3_mpac.protocol import RESUME_LINE
    from sb3_mpac.zoo import register_zoo_algos

    register_zoo_algos()
    state = load_snapshot(path)
    manager = state["extra"].get("manager")
    if manager is None:
        raise ValueError(f"{path} is a snapshot of a run not made by train.py: resume it in Python")
    print(RESUME_LINE.format(step=state["num_timesteps"], path=path), flush=True)
    manager.resume(state["model"], state["callbacks"], state["remaining"])
    manager.save_trained_model(state["model"])
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``rl_zoo3.train.train`` on ``argv`` (default: ``sys.argv[1:]``)."""
    import rl_zoo3.train

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.common.snapshot import SnapshotError
    from sb3_mpac.zoo import cost_experiment_manager, remove_empty_run, run_zoo

    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        resume_path = pop_flag(argv, "--resume")
        if resume_path is not None:
            if argv:
                raise ValueError(
                    f"--resume takes no other flags (the run's settings are in the snapshot), got {argv}"
                )
            return resume(resume_path)
        freq = snapshot_freq(pop_flag(argv, "--snapshot-freq"))
        given = pop_flag(argv, "--eval-cost-limit")
        budget = eval_cost_limit(given)
        new_argv = zoo_argv(argv)
        check_dict_values(new_argv)
        eval_freq = flag_value(new_argv, ("--eval-freq",)) or ""
        if given is not None and eval_freq.lstrip("-").isdigit() and int(eval_freq) <= 0:
            print(
                f"warning: --eval-cost-limit {given} selects among the evaluations during training, "
                f"and --eval-freq {eval_freq} makes none: no best_feasible_model.zip",
                file=sys.stderr,
            )
    except (ValueError, SnapshotError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    with cost_experiment_manager(snapshot_freq=freq, eval_cost_limit=budget) as managers:
        try:
            return run_zoo(rl_zoo3.train.train, new_argv, "train.py")
        except BaseException as e:
            for manager in managers:
                if remove_empty_run(manager.save_path):
                    print(
                        f"Removed {manager.save_path}: the run failed before it saved anything there",
                        file=sys.stderr,
                    )
            if isinstance(e, HyperparameterError | IncompatibleBufferError):  # named: no traceback
                conf = flag_value(new_argv, ("-conf", "--conf-file"))
                named = isinstance(e, HyperparameterError)
                source = f" (hyperparameters from {conf} and -params)" if named else ""
                print(f"error: {e}{source}", file=sys.stderr)
                return 2
            raise


if __name__ == "__main__":
    sys.exit(main())
