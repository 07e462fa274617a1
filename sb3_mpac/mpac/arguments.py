"""
What :class:`~sb3_mpac.mpac.mpac.MPAC` checks before it builds anything: every hyperparameter's type,
range and combination, the action space, the reward components the env and ``reward_risks`` give, and
that a file to load is a complete model zip of the right class. Each check raises a clear error that
names the bad value and what would be valid.
"""

from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import TrainFreq

from sb3_mpac.common.arguments import (
    HyperparameterError,
    require_bool,
    require_choice,
    require_int,
    require_number,
)
from sb3_mpac.common.risk import parse_risk
from sb3_mpac.common.safety import discounted_budget
from sb3_mpac.mpac.data_checks import env_attr

#: ``safety``
SAFETY_MODES = ("crpo", "lagrangian", None)
#: ``weighting``
WEIGHTINGS = ("influence", "fixed")
#: ``e_step``
E_STEPS = ("composite", "per_component")
#: ``constraint_states``
CONSTRAINT_STATES = ("replay", "recent", "episodes")
#: How the cost enters the per-component E-steps under the Lagrangian (``cost_e_step``)
COST_E_STEPS = ("mixture", "penalty", "hinge")
#: The next action of the cost head's TD target (``cost_target_action``)
COST_TARGET_ACTIONS = ("sampled", "mean")


def check_hyperparameters(model: Any) -> None:
    """Check every hyperparameter's type and range before anything is built (names: ``__init__``)."""
    if not callable(model.learning_rate):  # 0 is allowed: evaluation loads a model with it
        require_number("learning_rate", model.learning_rate, low_open=False)
    require_int("buffer_size", model.buffer_size)
    require_int("learning_starts", model.learning_starts, minimum=0)
    require_int("batch_size", model.batch_size)
    require_number("tau", model.tau, 0.0, 1.0)
    require_number("gamma", model.gamma, 0.0, 1.0, high_open=True)
    freq = model.train_freq
    if isinstance(freq, TrainFreq):  # converted already (a loaded model)
        pass
    elif isinstance(freq, tuple | list) and len(freq) == 2:
        require_int("train_freq[0]", freq[0])
        require_choice("train_freq[1]", freq[1], ("step", "episode"))
    else:
        require_int("train_freq (or a pair like (1, 'episode'))", freq)
    require_int("gradient_steps", model.gradient_steps, minimum=0, also=(-1,))
    for name in ("n_critics", "n_perturbations", "n_action_samples", "target_action_samples"):
        require_int(name, getattr(model, name))
    ints = ("target_update_interval", "influence_iters", "cost_horizon", "constraint_window")
    for name in (*ints, "constraint_episodes"):
        require_int(name, getattr(model, name))
    if model.constraint_states == "episodes" and model.constraint_episodes > model._stats_window_size:
        raise HyperparameterError(
            f"constraint_episodes={model.constraint_episodes} is more than the {model._stats_window_size} "
            "episodes kept (stats_window_size): raise stats_window_size or lower constraint_episodes"
        )
    if model.actor_target_update_interval is not None:
        require_int("actor_target_update_interval", model.actor_target_update_interval)
    require_int("verbose", model.verbose, minimum=0)
    if model.seed is not None:
        require_int("seed", model.seed, minimum=0)
    for name in ("kl_epsilon", "action_penalty_epsilon", "kl_mean_epsilon", "kl_std_epsilon"):
        require_number(name, getattr(model, name))
    for name in ("dual_lr", "influence_tau", "lagrangian_lr"):
        require_number(name, getattr(model, name))
    for name in ("init_dual_kl_mean", "init_dual_kl_std", "init_temperature"):
        require_number(name, getattr(model, name))
    for name in ("max_grad_norm", "critic_max_grad_norm"):
        if getattr(model, name) is not None:
            require_number(name, getattr(model, name))
    if model.q_bound_tolerance is not None:
        require_number("q_bound_tolerance", model.q_bound_tolerance, low_open=False)
    bools = ("shared_target_noise", "clip_critic_actions", "kl_per_dim_total", "normalize_values")
    for name in (*bools, "influence_normalize", "use_vector_reward", "robust", "clip_td_targets"):
        require_bool(name, getattr(model, name))
    require_bool("cuda_graph", model.cuda_graph)
    require_bool("optimize_memory_usage", model.optimize_memory_usage)
    require_number("cost_limit", model.cost_limit, low_open=False)
    if not isinstance(model.perturbation_epsilon, th.Tensor):
        require_number("perturbation_epsilon", model.perturbation_epsilon, low_open=False)
    eps_c = model.cost_perturbation_epsilon
    if eps_c is not None and not isinstance(eps_c, th.Tensor):
        require_number("cost_perturbation_epsilon", eps_c, low_open=False)
    require_choice("e_step_critic", model.e_step_critic, ("target", "online"))
    require_choice("td_policy", model.td_policy, ("target", "online"))
    require_choice("cost_target_action", model.cost_target_action, COST_TARGET_ACTIONS)
    require_choice("safety", model.safety, SAFETY_MODES)
    require_choice("e_step", model.e_step, E_STEPS)
    require_choice("weighting", model.weighting, WEIGHTINGS)
    require_choice("constraint_states", model.constraint_states, CONSTRAINT_STATES)
    require_choice("cost_e_step", model.cost_e_step, COST_E_STEPS)
    if model.lagrangian_pid is not None:
        gains = model.lagrangian_pid
        if not isinstance(gains, list | tuple) or len(gains) != 3:
            raise HyperparameterError(f"lagrangian_pid must be three gains (K_P, K_I, K_D), got {gains!r}")
        for gain_name, gain in zip(("K_P", "K_I", "K_D"), gains, strict=True):
            require_number(f"lagrangian_pid {gain_name}", gain, low_open=False)
        if model.safety != "lagrangian":
            raise HyperparameterError(
                f"lagrangian_pid={gains!r} needs safety='lagrangian', got safety={model.safety!r}"
            )
    require_number("lagrange_multiplier_min", model.lagrange_multiplier_min, low_open=False)
    if model.lagrange_multiplier_min > 0 and model.safety != "lagrangian":
        raise HyperparameterError(
            f"lagrange_multiplier_min={model.lagrange_multiplier_min!r} is a floor on the Lagrange "
            f"multiplier: it needs safety='lagrangian', got safety={model.safety!r}"
        )
    if model.lagrangian_pid_clip is not None:
        require_number("lagrangian_pid_clip", model.lagrangian_pid_clip)
        if model.lagrangian_pid is None:
            raise HyperparameterError(
                f"lagrangian_pid_clip={model.lagrangian_pid_clip!r} clips the PID integral: it needs "
                "lagrangian_pid (K_P, K_I, K_D)"
            )
    if model.cost_e_step != "mixture" and (model.e_step != "per_component" or model.safety != "lagrangian"):
        raise HyperparameterError(
            f"cost_e_step={model.cost_e_step!r} needs e_step='per_component' and safety='lagrangian', "
            f"got e_step={model.e_step!r}, safety={model.safety!r}"
        )
    if model.component_kl_epsilons is not None and model.e_step != "per_component":
        raise HyperparameterError(
            f"component_kl_epsilons={model.component_kl_epsilons!r} needs e_step='per_component', "
            f"got {model.e_step!r}"
        )
    if model.fixed_weights is not None and model.weighting != "fixed":
        raise HyperparameterError(
            f"fixed_weights={model.fixed_weights!r} needs weighting='fixed', got {model.weighting!r}"
        )
    parse_risk(model.cost_risk)
    # The budget conversion validates cost_limit, cost_horizon and gamma together
    discounted_budget(model.cost_limit, model.cost_horizon, model.gamma)


def check_action_space(model: Any) -> None:
    """A Box action space with finite bounds (the actor works in the normalized box)."""
    space, name = model.action_space, type(model).__name__
    if not isinstance(space, spaces.Box):
        raise ValueError(f"{name} supports only Box (continuous) action spaces, got {space}")
    if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
        raise ValueError(f"{name} needs finite action bounds, got low={space.low} high={space.high}")


def resolve_components(model: Any) -> tuple[list[str], list[str]]:
    """One risk spec and one name per reward component (see ``reward_risks``)."""
    risks = model.reward_risks
    if not model.use_vector_reward:
        names = ["reward"]
        env_m = 1
        if risks is None:
            risks = ["expectation"]
    else:
        env_risks, env_names = env_attr(model, "reward_risks"), env_attr(model, "reward_names")
        known = env_risks if env_risks is not None else env_names
        env_m = len(known) if known is not None else None
        if risks is None:
            risks = list(env_risks) if env_risks is not None else ["expectation"] * (env_m or 1)
        names = list(env_names) if env_names is not None else None
    if isinstance(risks, str):
        risks = [risks] * (env_m or 1)
    if isinstance(risks, tuple | list):
        risks = list(risks)
    else:
        raise ValueError(f"reward_risks must be None, a risk spec string or a list of specs, got {risks!r}")
    if len(risks) == 0:
        raise ValueError("reward_risks must not be empty: give one risk spec per reward component")
    if env_m is not None and len(risks) != env_m:
        what = "the scalar reward (use_vector_reward=False)" if not model.use_vector_reward else "the env"
        raise ValueError(
            f"reward_risks has {len(risks)} entries ({risks!r}) but {what} has {env_m} reward components"
        )
    for spec in risks:
        parse_risk(spec)
    if names is None or len(names) != len(risks):
        names = ["reward"] if len(risks) == 1 else [f"r{i}" for i in range(len(risks))]
    return [str(spec) for spec in risks], [str(name) for name in names]


def check_saved_model(path: Any, expected: str) -> None:
    """
    Raise a ``ValueError`` unless ``path`` (a path or file object, ``.zip`` optional as in SB3) is a
    complete model zip written by the sb3_mpac class named ``expected``.
    """
    import io
    import json
    import zipfile

    if isinstance(path, str | Path) and not Path(path).exists() and Path(f"{path}.zip").exists():
        path = f"{path}.zip"
    if not isinstance(path, str | Path | io.BufferedIOBase):
        return  # other file-like objects: SB3 reports what it finds
    if isinstance(path, str | Path) and not Path(path).exists():
        return  # SB3 names the missing file
    what = f"{path!s}"
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError) as error:
        raise ValueError(
            f"{what} is not a complete model zip ({error}); {expected}.load expects a file written by "
            "model.save() (a truncated or partly copied file gives this too)"
        ) from error
    finally:
        if isinstance(path, io.BufferedIOBase):
            path.seek(0)
    saved = data.get("algorithm_name")
    policy_module = data.get("policy_class", {}).get("__module__", "?")
    if saved is None and not str(policy_module).startswith("sb3_mpac"):
        raise ValueError(
            f"{what} holds a model of another library or algorithm (its policy comes from "
            f"{policy_module}), not an sb3_mpac model; {expected}.load cannot read it: load it with "
            "the class that saved it (e.g. stable_baselines3.SAC.load)"
        )
    if saved is not None and saved != expected:
        raise ValueError(
            f"{what} holds an sb3_mpac {saved} model, not one of class {expected}: load it with {saved}.load "
            f"(the classes differ in their defaults, e.g. safety, robust targets and weights)"
        )
