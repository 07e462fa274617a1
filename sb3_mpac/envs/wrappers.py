"""Vector-reward and perturbation wrappers, and generic cost / vector-reward adapters.

RWRL wrappers (each works on its own around the matching dm_control task: an
:class:`~sb3_mpac.envs.rwrl.RWRLEnv`, a ``shimmy.DmControlCompatibilityV0`` or a bare
``dm_control.rl.control.Environment``, which is put in shimmy's adapter first):

- :class:`VectorRewardWrapper` computes the paper's reward decomposition (Appendix G) from the
  physics after each step and puts it in ``info["vector_reward"]`` (float32); the scalar
  reward passes through unchanged.
- :class:`PerturbationWrapper` sets one physical parameter (``perturb_spec``, see
  :mod:`sb3_mpac.envs.perturbations`) by rebuilding the MuJoCo model at reset, only when the
  value changes, and reports ``info["perturbation"]`` (param -> current value; ``{}`` when
  nothing is perturbed).

Generic adapters for other environments (neither library needs to be installed):

- :class:`CostInfoWrapper`: takes the cost from a safety-gymnasium style 6-tuple
  ``(obs, reward, cost, terminated, truncated, info)`` or from a callable
  ``cost_fn(obs, action, info)`` and puts it in ``info["cost"]``.
- :class:`VectorRewardInfoWrapper`: takes an MO-Gymnasium style vector reward, puts it in
  ``info["vector_reward"]`` and returns the scalar ``weights @ reward`` (default weights all
  ones, i.e. the sum, as MO-Gymnasium's ``LinearReward`` does).

Episode statistics for SB3's ``Monitor`` (every ``gymnasium.make`` of the RWRL ids and of
``SafePointMass-v0`` has it outermost):

- :class:`EpisodeCostWrapper`: the running episode sum of ``info["cost"]`` in
  ``info["episode_cost"]`` and, per constraint, the number of violated steps so far in
  ``info["episode_violations_<name>"]``; on the episode's last step they are the episode's totals,
  so ``Monitor(env, info_keywords=episode_info_keywords(env))`` writes them to ``monitor.csv``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
from dm_control.suite import cartpole, common, quadruped, walker

from sb3_mpac.envs.perturbations import (
    PerturbSpec,
    check_domain_task,
    parse_perturb_spec,
    perturbed_model_xml,
)
from sb3_mpac.envs.rwrl import PROBES, REWARD_RISKS, TASKS


def _as_gym(env: gym.Env | dm_env.Environment) -> gym.Env:
    if isinstance(env, gym.Env):
        return env
    if isinstance(env, dm_env.Environment):
        from shimmy import DmControlCompatibilityV0

        return DmControlCompatibilityV0(env)
    raise TypeError(f"expected a gymnasium.Env or a dm_control environment, got {type(env).__name__}")


def _physics_of(env: gym.Env) -> Any:
    physics = getattr(env.unwrapped, "physics", None)
    if physics is None or not hasattr(physics, "reload_from_xml_string"):
        raise TypeError(
            f"{type(env.unwrapped).__name__} exposes no dm_control physics; wrap an RWRLEnv, a "
            "shimmy DmControlCompatibilityV0 or a dm_control.rl.control.Environment"
        )
    return physics


def _domain_task(env: gym.Env, domain: str | None, task: str | None) -> tuple[str, str]:
    """The dm_control domain/task: given, read from an RWRLEnv, or recognised from the dm task."""
    unwrapped = env.unwrapped
    if domain is None and task is None and hasattr(unwrapped, "domain") and hasattr(unwrapped, "task_name"):
        return unwrapped.domain, unwrapped.task_name
    if domain is None or task is None:
        dm_task = getattr(unwrapped, "task", None)
        if isinstance(dm_task, cartpole.Balance) and dm_task._swing_up and not dm_task._sparse:
            domain, task = domain or "cartpole", task or "swingup"
        elif isinstance(dm_task, walker.PlanarWalker):
            speeds = {walker._WALK_SPEED: "walk", walker._RUN_SPEED: "run"}
            domain, task = domain or "walker", task or speeds.get(dm_task._move_speed)
        elif isinstance(dm_task, quadruped.Move):
            speeds = {quadruped._WALK_SPEED: "walk", quadruped._RUN_SPEED: "run"}
            domain, task = domain or "quadruped", task or speeds.get(dm_task._desired_speed)
    if domain is None or task is None:
        raise ValueError(
            "cannot tell the dm_control task of this env; pass domain= and task= "
            "(cartpole/swingup, walker/walk|run, quadruped/walk|run)"
        )
    check_domain_task(domain, task)
    return domain, task


def _paper_safety_coeff(domain: str, task: str) -> float:
    return next(t.safety_coeff for t in TASKS.values() if (t.domain, t.task) == (domain, task))


class VectorRewardWrapper(gym.Wrapper):
    """Adds the paper's reward components (Appendix G) as ``info["vector_reward"]``.

    Exposes ``reward_names`` and ``reward_risks`` (``["cvar_0.5", "cvar_0.3", "cvar_0.1"]``).

    :param env: an RWRL/dm_control env of cartpole swingup, walker walk/run or quadruped walk/run
    :param domain: dm_control domain (read from the env when it can be)
    :param task: dm_control task (read from the env when it can be)
    :param upright_margin: quadruped only: margin of the upright component, 1.0 = paper
        (Table 7, default), 2.0 = dm_control's reward term
    """

    def __init__(
        self,
        env: gym.Env | dm_env.Environment,
        domain: str | None = None,
        task: str | None = None,
        upright_margin: float | None = None,
    ) -> None:
        env = _as_gym(env)
        super().__init__(env)
        self.domain, self.task_name = _domain_task(env, domain, task)
        if upright_margin is not None:
            if self.domain != "quadruped":
                raise ValueError(f"upright_margin applies only to quadruped, not {self.domain}")
            if (
                isinstance(upright_margin, bool)
                or not isinstance(upright_margin, int | float)
                or upright_margin <= 0
            ):
                raise ValueError(
                    f"upright_margin must be a positive number (paper 1.0, dm_control 2.0), "
                    f"got {upright_margin!r}"
                )
        self.upright_margin = 1.0 if upright_margin is None else float(upright_margin)
        safety_coeff = getattr(
            env.unwrapped, "safety_coeff", _paper_safety_coeff(self.domain, self.task_name)
        )
        self._probe = PROBES[self.domain](_physics_of(env), self.task_name, safety_coeff, self.upright_margin)
        self.reward_names: list[str] = list(self._probe.reward_names)
        self.reward_risks: list[str] = list(REWARD_RISKS)
        # Every component is a product of dm_control tolerances: in [0, 1] (read by MPAC's guard)
        self.vector_reward_range = [(0.0, 1.0)] * len(self.reward_names)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._probe.bind(_physics_of(self.env))  # the model may have been rebuilt
        components = self._probe.reward_components(self._probe.base_reward())
        info["vector_reward"] = np.array(components, dtype=np.float32)  # of the initial state
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["vector_reward"] = np.array(self._probe.reward_components(float(reward)), dtype=np.float32)
        return obs, reward, terminated, truncated, info


class PerturbationWrapper(gym.Wrapper):
    """Sets a physical parameter by rebuilding the model at reset (RWRL perturbations).

    ``perturb_spec`` (see :mod:`sb3_mpac.envs.perturbations`): ``None`` (no perturbation),
    ``{"param": p, "value": v}`` or ``{"param": p, "scheduler": "uniform", "min": a, "max": b,
    "period": k}``. Uniform values are drawn from the wrapper's generator, which
    ``reset(seed=...)`` reseeds (the episode count restarts there too). The model is rebuilt
    only when the value differs from the one it was last built with.

    :param env: an RWRL/dm_control env of one of the five tasks
    :param perturb_spec: the perturbation, or ``None``
    :param domain: dm_control domain (read from the env when it can be)
    :param task: dm_control task (read from the env when it can be)
    """

    _SEED_KEY = (0x5EED,)  # keeps the draws independent of the env's own seeded streams

    def __init__(
        self,
        env: gym.Env | dm_env.Environment,
        perturb_spec: dict[str, Any] | PerturbSpec | None = None,
        domain: str | None = None,
        task: str | None = None,
    ) -> None:
        env = _as_gym(env)
        super().__init__(env)
        self.domain, self.task_name = _domain_task(env, domain, task)
        self.perturb_spec = parse_perturb_spec(self.domain, perturb_spec)
        _physics_of(env)
        self._rng = np.random.default_rng()
        self._episodes = 0
        self._value: float | None = None
        self._built_value: float | None = None  # None: the model is the task's own
        self.n_rebuilds = 0

    @property
    def perturbation(self) -> dict[str, float]:
        """The current parameter value (``{}`` when unperturbed or before the first reset)."""
        if self.perturb_spec is None or self._value is None:
            return {}
        return {self.perturb_spec.param: self._value}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        spec = self.perturb_spec
        if seed is not None:
            self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=self._SEED_KEY))
            self._episodes = 0
        if spec is not None:
            if self._value is None or spec.scheduler == "constant" or self._episodes % spec.period == 0:
                self._value = spec.sample(self._rng)
            if self._value != self._built_value:
                xml = perturbed_model_xml(self.domain, self.task_name, spec.param, self._value)
                _physics_of(self.env).reload_from_xml_string(xml, common.ASSETS)
                self._built_value = self._value
                self.n_rebuilds += 1
        self._episodes += 1
        obs, info = self.env.reset(seed=seed, options=options)
        info["perturbation"] = self.perturbation
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["perturbation"] = {self.perturb_spec.param: self._value} if self._value is not None else {}
        return obs, reward, terminated, truncated, info


class CostInfoWrapper(gym.Wrapper):
    """Puts a safety cost in ``info["cost"]`` and returns the Gymnasium 5-tuple.

    :param env: a safety-gymnasium style env whose ``step`` returns
        ``(obs, reward, cost, terminated, truncated, info)``, or any Gymnasium env with ``cost_fn``
    :param cost_fn: ``cost_fn(obs, action, info) -> float``; when given, ``step`` must return the
        usual 5-tuple and the cost comes from this callable
    """

    def __init__(
        self, env: gym.Env, cost_fn: Callable[[Any, Any, dict[str, Any]], float] | None = None
    ) -> None:
        if cost_fn is not None and not callable(cost_fn):
            raise TypeError(f"cost_fn must be callable cost_fn(obs, action, info) -> float, got {cost_fn!r}")
        super().__init__(env)
        self.cost_fn = cost_fn

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        out = self.env.step(action)
        expected = 5 if self.cost_fn is not None else 6
        if len(out) != expected:
            form = (
                "(obs, reward, terminated, truncated, info) with cost_fn"
                if self.cost_fn is not None
                else "(obs, reward, cost, terminated, truncated, info) without cost_fn"
            )
            raise ValueError(f"step returned a {len(out)}-tuple; CostInfoWrapper expects {form}")
        if self.cost_fn is None:
            obs, reward, cost, terminated, truncated, info = out
        else:
            obs, reward, terminated, truncated, info = out
            cost = self.cost_fn(obs, action, info)
        info = dict(info)
        info["cost"] = float(cost)
        return obs, reward, terminated, truncated, info


class VectorRewardInfoWrapper(gym.Wrapper):
    """MO-Gymnasium style vector reward -> ``info["vector_reward"]`` and a scalar ``weights @ r``.

    The reward dimension comes from ``weights``, else ``reward_names``, else the env's
    ``reward_space`` (MO-Gymnasium envs have one). Default weights are all ones: the returned
    scalar is the sum of the components.

    :param env: an env whose ``step`` returns a vector reward
    :param weights: scalarisation weights, default ones
    :param reward_names: component names (``reward_names`` attribute), default ``reward_0``, ...
    :param reward_risks: risk spec per component (``reward_risks`` attribute), default
        ``"expectation"`` for each
    """

    def __init__(
        self,
        env: gym.Env,
        weights: Sequence[float] | np.ndarray | None = None,
        reward_names: Sequence[str] | None = None,
        reward_risks: Sequence[str] | None = None,
    ) -> None:
        super().__init__(env)
        if weights is not None:
            dim = int(np.asarray(weights).size)
        elif reward_names is not None:
            dim = len(reward_names)
        else:
            space = getattr(env.unwrapped, "reward_space", None)
            if space is None or getattr(space, "shape", None) is None or len(space.shape) != 1:
                raise ValueError(
                    "cannot tell the reward dimension: the env has no 1-d reward_space; "
                    "pass weights= or reward_names="
                )
            dim = int(space.shape[0])
        self.weights = np.ones(dim) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(self.weights)):
            raise ValueError(f"weights must be finite numbers, got {weights!r}")
        self.reward_names = (
            list(reward_names) if reward_names is not None else [f"reward_{i}" for i in range(dim)]
        )
        self.reward_risks = list(reward_risks) if reward_risks is not None else ["expectation"] * dim
        for name, value in (("reward_names", self.reward_names), ("reward_risks", self.reward_risks)):
            if len(value) != dim:
                raise ValueError(f"{name} has {len(value)} entries, the reward has {dim} components")

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        vector = np.asarray(reward, dtype=np.float64).reshape(-1)
        if vector.shape != self.weights.shape:
            raise ValueError(
                f"step returned a reward of shape {np.shape(reward)}, expected "
                f"({self.weights.size},) vector rewards"
            )
        info = dict(info)
        info["vector_reward"] = vector.astype(np.float32)
        return obs, float(self.weights @ vector), terminated, truncated, info


#: prefix of the per-constraint violation counts that :class:`EpisodeCostWrapper` puts in ``info``
VIOLATIONS_PREFIX = "episode_violations_"


def violation_key(constraint: str) -> str:
    """The ``info`` key of the episode's violation count of one constraint: ``episode_violations_<name>``."""
    return f"{VIOLATIONS_PREFIX}{constraint}"


class EpisodeCostWrapper(gym.Wrapper):
    """Running episode sums of the cost and of each constraint's violations, in every step's ``info``.

    After each step ``info["episode_cost"]`` is the sum of ``info["cost"]`` over the episode's steps
    so far and, for each name in ``constraint_names``, ``info["episode_violations_<name>"]`` the
    number of steps so far whose ``info["constraints"]`` flag of that constraint was False (flags are
    True where satisfied, in ``constraint_names`` order). The keys are there at every step, so the
    info of the episode's last step holds the episode's totals whichever wrapper ends it (a
    ``TimeLimit`` outside included): ``Monitor(env, info_keywords=episode_info_keywords(env))``
    writes them as ``monitor.csv`` columns. ``reset`` starts the sums again (its info is unchanged).

    :param env: an env whose ``step`` puts a scalar cost in ``info["cost"]`` (see
        :class:`CostInfoWrapper` for envs that do not)
    :param constraint_names: the constraints whose violations are counted; default the env's
        ``constraint_names`` attribute when it has one, else none (only the cost is summed)
    """

    def __init__(self, env: gym.Env, constraint_names: Sequence[str] | None = None) -> None:
        super().__init__(env)
        if constraint_names is None:
            try:
                constraint_names = env.get_wrapper_attr("constraint_names")
            except AttributeError:
                constraint_names = ()
        if isinstance(constraint_names, str) or not all(isinstance(n, str) for n in constraint_names):
            raise TypeError(f"constraint_names must be a sequence of names, got {constraint_names!r}")
        self.constraint_names: list[str] = list(constraint_names)
        self._keys = [violation_key(name) for name in self.constraint_names]
        self._cost = 0.0
        self._violations = np.zeros(len(self.constraint_names), dtype=np.int64)

    @property
    def info_keywords(self) -> tuple[str, ...]:
        """The ``info`` keys this wrapper adds, for ``Monitor(info_keywords=...)``."""
        return ("episode_cost", *self._keys)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._cost = 0.0
        self._violations[:] = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if "cost" not in info:
            raise ValueError(
                "EpisodeCostWrapper needs info['cost'] from every step; this env gives info keys "
                f"{sorted(info)}: wrap it with CostInfoWrapper first"
            )
        self._cost += float(info["cost"])
        info["episode_cost"] = self._cost
        if self._keys:
            flags = np.asarray(info.get("constraints", ()), dtype=bool).reshape(-1)
            if flags.shape != self._violations.shape:
                raise ValueError(
                    f"info['constraints'] has {flags.size} flags, expected one per constraint of "
                    f"{self.constraint_names}"
                )
            self._violations += ~flags
            for key, count in zip(self._keys, self._violations.tolist(), strict=True):
                info[key] = count
        return obs, reward, terminated, truncated, info
