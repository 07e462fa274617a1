"""Glue between sb3_mpac and the RL Baselines3 Zoo (``rl_zoo3``).

The Zoo keeps one dict, ``rl_zoo3.ALGOS`` (name -> algorithm class), that both
``rl_zoo3.train`` and ``rl_zoo3.exp_manager`` read. :func:`register_zoo_algos` adds the
paper's methods to it, so every Zoo command (train, enjoy, ``-optimize`` aside) accepts
``--algo mpac`` and friends. ``dr`` (Domain Randomization) is the class ``MPO``: what makes
it DR is its hyperparameter file, whose ``env_kwargs`` put the uniform perturbation of the
env's test parameter over RAMU's training range on the *training* env (Queeney & Benosman 2023).

The hyperparameter files live in ``zoo_hyperparams/<algo>.yml`` at the root of the
repository; :func:`hyperparams_file` finds them.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from stable_baselines3.common.base_class import BaseAlgorithm

#: the ``--algo`` values this package adds to the Zoo, in the paper's Table 1 order
ZOO_ALGO_NAMES: tuple[str, ...] = ("mpo", "crpo", "dr", "vdsafe", "ramu", "mpac")

#: Zoo name -> name of the class exported by ``sb3_mpac``
_CLASS_NAMES: dict[str, str] = {
    "mpac": "MPAC",
    "mpo": "MPO",
    "crpo": "CRPO",
    "vdsafe": "VDSafe",
    "ramu": "RAMU",
    "dr": "MPO",
}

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
    :return: ``zoo_hyperparams/<algo>.yml``
    """
    if algo not in _CLASS_NAMES:
        raise ValueError(f"Unknown algo {algo!r}; valid sb3_mpac algos: {', '.join(ZOO_ALGO_NAMES)}")
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise FileNotFoundError(
            f"Hyperparameter file {path} not found (is sb3_mpac installed from a checkout?)"
        )
    return path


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
