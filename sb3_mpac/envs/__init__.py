"""Real-World RL Suite tasks as Gymnasium environments.

Importing this package (``import sb3_mpac`` does) registers the five ids of the paper (and the
toy tasks ``SafePointMass-v0``, ``RestTrap-v0`` and ``PointMass-v0`` of :mod:`sb3_mpac.envs.toy`):

>>> import gymnasium as gym, sb3_mpac
>>> env = gym.make("WalkerWalk-RWRL", safety_coeff=0.25, perturb_spec={"param": "torso_length", "value": 0.4})

Options (``gymnasium.make`` kwargs): ``safety_coeff`` (float in [0, 1]), ``constraints`` (names
counted by the cost), ``perturb_spec`` (see :mod:`sb3_mpac.envs.perturbations`),
``upright_margin`` (quadruped: 1.0 = paper Table 7, default; 2.0 = dm_control) and
``render_mode`` (``"rgb_array"``). See :mod:`sb3_mpac.envs.rwrl` for what ``step`` returns.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from sb3_mpac.envs.perturbations import PARAMETERS
from sb3_mpac.envs.rwrl import PROBES, TASKS, RWRLEnv, make_rwrl_env
from sb3_mpac.envs.toy import RestTrapEnv, SafePointMassEnv
from sb3_mpac.envs.wrappers import (
    CostInfoWrapper,
    EpisodeCostWrapper,
    PerturbationWrapper,
    VectorRewardInfoWrapper,
    VectorRewardWrapper,
    violation_key,
)

RWRL_IDS: tuple[str, ...] = (
    "CartpoleSwingup-RWRL",
    "WalkerWalk-RWRL",
    "WalkerRun-RWRL",
    "QuadrupedWalk-RWRL",
    "QuadrupedRun-RWRL",
)

# Paper Table 4 (evaluation) and RAMU's domain-randomization ranges (Queeney & Benosman 2023).
_TEST_PERTURBATION = {
    "cartpole": ("pole_length", 0.75, 1.25),
    "walker": ("torso_length", 0.10, 0.50),
    "quadruped": ("torso_density", 500.0, 1500.0),
}
_DR_RANGE = {
    "cartpole": (0.875, 1.125),
    "walker": (0.20, 0.40),
    "quadruped": (750.0, 1250.0),
}


def _domain(env_id: str) -> str:
    if env_id not in TASKS:
        raise ValueError(f"unknown RWRL env id {env_id!r}; valid ids: {list(RWRL_IDS)}")
    return TASKS[env_id].domain


def test_perturbation(env_id: str) -> tuple[str, float, float, float]:
    """The paper's evaluation perturbation (Table 4) of a task: ``(param, low, high, nominal)``.

    :param env_id: one of :data:`RWRL_IDS`
    """
    domain = _domain(env_id)
    param, low, high = _TEST_PERTURBATION[domain]
    return param, low, high, PARAMETERS[domain][param].nominal


test_perturbation.__test__ = False  # a library helper, not a pytest test


def dr_perturb_spec(env_id: str) -> dict[str, Any]:
    """RAMU's domain-randomization ``perturb_spec`` for a task: uniform at every reset.

    :param env_id: one of :data:`RWRL_IDS`
    """
    domain = _domain(env_id)
    param = _TEST_PERTURBATION[domain][0]
    low, high = _DR_RANGE[domain]
    return {"param": param, "scheduler": "uniform", "min": low, "max": high, "period": 1}


def make_dr_env(env_id: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make(env_id, perturb_spec=dr_perturb_spec(env_id), **kwargs)``: Domain Randomization.

    :param env_id: one of :data:`RWRL_IDS`
    :param kwargs: other ``gymnasium.make`` kwargs (not ``perturb_spec``)
    """
    if "perturb_spec" in kwargs:
        raise ValueError(
            f"make_dr_env sets perturb_spec itself (to {dr_perturb_spec(env_id)}); got "
            f"perturb_spec={kwargs['perturb_spec']!r}; use gymnasium.make for another one"
        )
    return gym.make(env_id, perturb_spec=dr_perturb_spec(env_id), **kwargs)


def episode_info_keywords(env: str | gym.Env) -> tuple[str, ...]:
    """The episode statistics an env puts in the info of an episode's last step, for SB3's ``Monitor``.

    ``Monitor(env, info_keywords=episode_info_keywords(env))`` writes them as ``monitor.csv``
    columns: ``episode_cost`` (the episode's cost sum) and ``episode_violations_<name>`` (steps with
    constraint ``<name>`` violated) per constraint, from :class:`EpisodeCostWrapper`.

    :param env: a Gymnasium id (the RWRL ids, ``SafePointMass-v0`` and ``RestTrap-v0`` have them, other
        ids none) or
        an env (the keys of the :class:`EpisodeCostWrapper` in its wrapper chain, if any)
    :return: the keys, ``()`` when the env has none
    """
    if isinstance(env, str):
        if env in TASKS:
            names = PROBES[TASKS[env].domain].constraint_names
        elif env == "SafePointMass-v0":
            names = SafePointMassEnv.constraint_names
        elif env == "RestTrap-v0":
            names = RestTrapEnv.constraint_names
        else:
            return ()
        return ("episode_cost", *(violation_key(name) for name in names))
    layer = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, EpisodeCostWrapper):
            return layer.info_keywords
        layer = layer.env
    return ()


def _register() -> None:
    for env_id in RWRL_IDS:
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="sb3_mpac.envs.rwrl:make_rwrl_env",
                kwargs={"env_id": env_id},
                max_episode_steps=1000,
            )
    # A tiny env with a cost and a vector reward, for quick checks (sb3_mpac.envs.toy)
    if "SafePointMass-v0" not in gym.registry:
        gym.register(id="SafePointMass-v0", entry_point="sb3_mpac.envs.toy:make_safe_point_mass_env")
    if "RestTrap-v0" not in gym.registry:
        gym.register(id="RestTrap-v0", entry_point="sb3_mpac.envs.toy:make_rest_trap_env")
    if "PointMass-v0" not in gym.registry:
        gym.register(id="PointMass-v0", entry_point="sb3_mpac.envs.toy:PointMassEnv")


_register()

__all__ = [
    "RWRL_IDS",
    "CostInfoWrapper",
    "EpisodeCostWrapper",
    "PerturbationWrapper",
    "RWRLEnv",
    "VectorRewardInfoWrapper",
    "VectorRewardWrapper",
    "dr_perturb_spec",
    "episode_info_keywords",
    "make_dr_env",
    "make_rwrl_env",
    "test_perturbation",
    "violation_key",
]
