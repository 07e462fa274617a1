"""
What :class:`~sb3_mpac.mpac.mpac.MPAC` reads from the env's data and checks while it collects and
trains: the per-step reward and cost ranges the env declares (``reward_range``, ``vector_reward_range``,
``cost_range``), which the TD-target clip and the divergence guard use, checked against every stored
value; the ``info`` entries a configuration needs and the env does not give; and the divergence guard's
error message.
"""

import inspect
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3

from sb3_mpac.common.buffers import MultiObjectiveReplayBuffer
from sb3_mpac.common.guard import DivergenceError

#: Where this package and SB3 live: warnings point at the first frame outside them (the user's code)
_LIBRARY_DIRS = (
    str(Path(__file__).resolve().parents[1]),
    str(Path(stable_baselines3.__file__).resolve().parent),
)


def user_stacklevel() -> int:
    """The ``stacklevel`` of a warning that points at the first caller outside sb3_mpac and SB3."""
    frame, level = inspect.currentframe(), 1
    while frame is not None and frame.f_code.co_filename.startswith(_LIBRARY_DIRS):
        frame, level = frame.f_back, level + 1
    return max(level - 1, 1)


def env_attr(model: Any, name: str) -> Any:
    """
    Attribute ``name`` of the model's env 0 (through wrappers), ``None`` where it has none. Asked with
    ``has_attr`` first: a ``SubprocVecEnv`` worker asked for an attribute its env lacks dies (``EOFError``).
    """
    if not model.env.has_attr(name):  # type: ignore[union-attr]
        return None
    try:
        return model.env.get_attr(name, indices=[0])[0]  # type: ignore[union-attr]
    except AttributeError:
        return None


def declared_ranges(model: Any) -> tuple[list[tuple[float, float] | None], dict[str, str]]:
    """
    Per head, the per-step range of its reward (or cost) the env declares (``None`` if unknown), and per
    head name which attribute declared it (``""`` where none did).
    """
    assert model.component_names is not None
    m = len(model.component_names)
    ranges: list[tuple[float, float] | None] = [None] * (m + 1)
    sources = dict.fromkeys([*model.component_names, "cost"], "")
    if model.env is not None:
        if model.use_vector_reward:
            vector_range = env_attr(model, "vector_reward_range")
            if vector_range is not None and len(vector_range) == m:
                ranges[:m] = [tuple(pair) for pair in vector_range]
                sources.update(dict.fromkeys(model.component_names, "vector_reward_range"))
        elif m == 1 and (reward_range := env_attr(model, "reward_range")) is not None:
            ranges[0] = tuple(reward_range)
            sources[model.component_names[0]] = "reward_range"
        if (cost_range := env_attr(model, "cost_range")) is not None:
            ranges[m] = tuple(cost_range)
            sources["cost"] = "cost_range"
    return ranges, sources


def checked_ranges(
    ranges: list[tuple[float, float] | None],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """
    The declared per-head ranges (:func:`declared_ranges`) as the arrays ``(low, high, low_checked,
    high_checked)`` that :func:`check_declared_ranges` compares every stored value with, infinite where a
    head declares none; ``None`` where no head declares one. The checked bounds are widened by a relative
    1e-6: stored as float32, a value on a bound may round past it by one float32 step.
    """
    if all(r is None for r in ranges):
        return None
    low = np.array([-np.inf if r is None else r[0] for r in ranges], dtype=np.float64)
    high = np.array([np.inf if r is None else r[1] for r in ranges], dtype=np.float64)
    finite = np.nan_to_num(np.stack([low, high]), posinf=0.0, neginf=0.0)
    slack = 1e-6 * np.maximum(1.0, np.abs(finite))
    return low, high, low - slack[0], high + slack[1]


def check_declared_ranges(model: Any, buffer: Any) -> None:
    """
    The rewards, vector rewards and costs just stored against the per-step ranges the env declares,
    where the TD-target clip or the divergence guard uses them: a value outside is a declared range
    that does not hold (e.g. a wrapper that rescales or negates the reward without declaring its
    own), and the targets would be clipped to the wrong interval. Raises before any update uses it.
    """
    ranges = model._checked_ranges
    if ranges is None or not isinstance(buffer, MultiObjectiveReplayBuffer):
        return
    low, high, low_checked, high_checked = ranges
    row = (buffer.pos - 1) % buffer.buffer_size
    values = np.concatenate([buffer.vector_rewards[row], buffer.costs[row][:, None]], axis=1)  # (E, H)
    outside = (values < low_checked) | (values > high_checked)
    if not outside.any():
        return
    env_index, head = (int(i) for i in np.argwhere(outside)[0])
    assert model.component_names is not None
    names = [*model.component_names, "cost"]
    attr = model._bound_sources[names[head]]
    if head == len(names) - 1:
        what = "info['cost']"
    elif attr == "reward_range":
        what = "reward"
    else:
        what = f"component {head} ({names[head]!r}) of info['vector_reward']"
    hint = {
        "reward_range": "reward_range = (low, high)",
        "vector_reward_range": "vector_reward_range = [(low, high), ...] (one pair per component)",
        "cost_range": "cost_range = (low, high)",
    }[attr]
    raise ValueError(
        f"The {what} of env index {env_index} is {values[env_index, head]:.6g}, outside "
        f"[{low[head]:.6g}, {high[head]:.6g}], the per-step range declared by {attr} of "
        f"{range_owner(model, attr)}. {type(model).__name__} clips the {names[head]!r} head's TD targets "
        f"to the interval this range allows (clip_td_targets) and checks them against it "
        f"(q_bound_tolerance), so it would train on wrong targets. If a wrapper changes it, declare the "
        f"wrapper's own range (a class attribute: {hint}), or pass clip_td_targets=False and "
        "q_bound_tolerance=None to use no declared range. Stopped before any update used it."
    )


def range_owner(model: Any, attr: str) -> str:
    """Which env or wrapper in env 0's chain declares ``attr`` (its class name), as far as visible."""
    venv = model.env
    while venv is not None and hasattr(venv, "venv"):  # VecEnv wrappers (VecNormalize, ...)
        venv = venv.venv
    env = getattr(venv, "envs", [None])[0]
    while env is not None:
        if attr in vars(type(env)) or attr in vars(env):
            return type(env).__name__
        env = getattr(env, "env", None)
    return "the env"


def warn_missing_info(model: Any, buffer: Any) -> None:
    """Once each: the env lacks an ``info`` entry that this configuration reads."""
    name, warned = type(model).__name__, model._warned_missing
    if getattr(buffer, "missing_cost", False) and model.safety is not None and "cost" not in warned:
        warned.add("cost")
        warnings.warn(
            f"{name}: the env gives no info['cost'], so every cost is 0 and the safety constraint "
            f"(safety={model.safety!r}) never binds: the constraint is inactive. Give the env a cost "
            "(e.g. sb3_mpac.envs.CostInfoWrapper) or pass safety=None",
            stacklevel=user_stacklevel(),
        )
    if getattr(buffer, "missing_vector_reward", False) and "vector_reward" not in warned:
        warned.add("vector_reward")
        warnings.warn(
            f"{name}: the env gives no info['vector_reward'], so the scalar reward is the single "
            "reward component (one reward critic, no influence weights). Give the env a vector "
            "reward (e.g. sb3_mpac.envs.VectorRewardInfoWrapper) or pass use_vector_reward=False",
            stacklevel=user_stacklevel(),
        )


def episode_length(model: Any) -> int | None:
    """
    The number of steps after which the model's env (env 0) ends its episodes, where it says so: the
    shorter of its ``max_episode_steps`` attribute (e.g. the toy tasks') and its ``TimeLimit``
    (``spec.max_episode_steps``); ``None`` where neither is known.
    """
    if model.env is None:
        return None
    spec = env_attr(model, "spec")
    known = [env_attr(model, "max_episode_steps"), env_attr(model, "_max_episode_steps")]  # (the TimeLimit's)
    known.append(getattr(spec, "max_episode_steps", None))
    lengths = [int(v) for v in known if isinstance(v, int | np.integer) and not isinstance(v, bool) and v > 0]
    return min(lengths) if lengths else None


def warn_cost_horizon(model: Any) -> None:
    """
    Before training (``_setup_model`` runs once per model): ``cost_limit`` is a budget per episode of
    ``cost_horizon`` steps (it becomes the discounted budget ``(B / cost_horizon) / (1 - gamma)``), and
    the env ends its episodes after a different number of steps, so the budget the constraint keeps is
    not the one asked for. Not on a loaded model that has trained (``num_timesteps > 0``): it was said
    when it trained.
    """
    if model.safety is None or model.num_timesteps > 0:
        return
    steps = episode_length(model)
    if steps is None or steps == model.cost_horizon:
        return
    per_step = model.cost_limit / model.cost_horizon
    warnings.warn(
        f"{type(model).__name__}: cost_limit={model.cost_limit} is a budget per episode of "
        f"cost_horizon={model.cost_horizon} steps ({per_step:g} per step on average), but the env ends its "
        f"episodes after {steps} steps, so the constraint keeps about {per_step * steps:g} per episode "
        f"of the env. Pass cost_horizon={steps} for a budget of {model.cost_limit} per episode of the env",
        stacklevel=user_stacklevel(),
    )


def warn_norm_reward(model: Any) -> None:
    """Once: a ``VecNormalize`` that normalizes the reward has no effect on MPAC's training."""
    vec_normalize = model._vec_normalize_env
    normalizes_reward = vec_normalize is not None and vec_normalize.norm_reward
    if normalizes_reward and "norm_reward" not in model._warned_missing:
        model._warned_missing.add("norm_reward")
        warnings.warn(
            f"{type(model).__name__}: VecNormalize(norm_reward=True) has no effect on training: the "
            "critics learn from the raw rewards, vector rewards and costs stored in the replay buffer "
            "(the units of the declared ranges, the TD-target clip and the divergence guard); "
            "normalize_values=True (the default) scales each critic head by its own return statistics "
            "instead. Pass norm_reward=False (RL Zoo: normalize: "
            '"dict(norm_obs=True, norm_reward=False)") to silence this',
            stacklevel=user_stacklevel(),
        )


def divergence_error(model: Any, row: list[float]) -> DivergenceError:
    """
    The divergence guard's error for the update after the model's ``_n_updates`` (its statistics ``row``:
    the block's ``_stat_names``, then the TD targets' per-head minima and maxima): the statistic that is
    not finite, or the head whose target left its interval (``_target_bounds``).
    """
    assert model.component_names is not None
    heads = [*model.component_names, "cost"]
    n_heads = len(heads)
    low, high = model._target_bounds.tolist()
    number = model._n_updates + 1
    stats = dict(zip(model._stat_names, row, strict=False))
    for name, value in stats.items():
        if not np.isfinite(value):
            return DivergenceError(f"update {number}: train/{name} is {value}; training stopped")
    t_min, t_max = row[-2 * n_heads : -n_heads], row[-n_heads:]
    for head, lo, hi, v_min, v_max in zip(heads, low, high, t_min, t_max, strict=True):
        if not (lo <= v_min and v_max <= hi):
            value = v_min if v_min < lo else v_max
            return DivergenceError(
                f"update {number}: a TD target of the {head!r} head is {value:.6g}, outside "
                f"[{lo:.6g}, {hi:.6g}], what its rewards allow (the env's {model._bound_sources[head]} "
                f"over 1 - gamma = {1 - model.gamma:g}, widened by q_bound_tolerance="
                f"{model.q_bound_tolerance}): the critic diverges; training stopped (nothing was saved). "
                "q_bound_tolerance=None switches this range check off"
            )
    return DivergenceError(f"update {number}: non-finite statistics; training stopped")
