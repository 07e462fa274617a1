"""The five Real-World RL Suite tasks of the paper, built on ``dm_control.suite``.

``realworldrl_suite`` is not on PyPI, so the tasks are rebuilt here after the suite
(Dulac-Arnold et al. 2020) on dm_control (Tunyasuvunakool et al. 2020):

- :class:`RWRLEnv` is a thin ``gymnasium.Env`` over the dm_control physics and task. It steps
  the physics exactly as ``dm_control.rl.control.Environment`` does, returns the dm_control
  reward, the task's observations flattened into one float32 vector (constraint flags are
  *not* part of it), and puts the RWRL constraint flags (True = satisfied) and the cost of
  the active constraints in ``info``. Episodes are 1000 steps and end truncated.
- One probe class per domain (:class:`CartpoleProbe`, :class:`WalkerProbe`,
  :class:`QuadrupedProbe`) reads the physics with cheap numpy/scalar math: constraint
  flags, the dm_control reward and the paper's reward components (Appendix G, Tables 5-7),
  which :class:`~sb3_mpac.envs.wrappers.VectorRewardWrapper` puts in
  ``info["vector_reward"]``.
- :func:`make_rwrl_env` is the ``gymnasium.make`` entry point: it validates the options and
  composes ``EpisodeCostWrapper(PerturbationWrapper(VectorRewardWrapper(RWRLEnv)))`` (the last
  adds the running episode cost and violation counts to ``info``, for SB3's ``Monitor``).

Reward components (CVaR levels 0.5 / 0.3 / 0.1 in this order, Appendix G):

- cartpole: ``[upright * small_control, small_velocity * centered, base]``
- walker: ``[base, upright, stand]`` with ``base = stand * (5 move + 1) / 6``
- quadruped: ``[move, upright, move * upright]``

Quadruped upright: the paper (Table 7) defines the upright component as a tolerance of the
torso's zz with ``margin = 1``, while dm_control's reward uses ``margin = 2``
(``1 + cos(0)`` in dm_control's ``quadruped.py``). Following the project rule, the default is the paper's
(``upright_margin=1.0``, so component 2 = component 0 x component 1 but not the base reward);
``upright_margin=2.0`` gives dm_control's term, under which the base reward equals
component 0 x component 1. The scalar reward returned by ``step`` is always dm_control's.

Quadruped resets upright with a uniformly random heading (yaw), as RWRL does, instead of
dm_control's random full orientation.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from dm_control.rl import control
from dm_control.suite import base, cartpole, common, quadruped, walker
from gymnasium import spaces

from sb3_mpac.envs.perturbations import base_model_xml, check_domain_task

EPISODE_STEPS = 1000
#: Appendix G: CVaR level of each reward component, in component order (all domains).
REWARD_RISKS: tuple[str, ...] = ("cvar_0.5", "cvar_0.3", "cvar_0.1")


@dataclass(frozen=True)
class RWRLTask:
    """One task of the paper (Table 3).

    :param env_id: the Gymnasium id
    :param domain: dm_control domain
    :param task: dm_control task
    :param safety_coeff: the paper's safety coefficient ``c``
    :param constraint: the constraint that counts toward the cost
    """

    env_id: str
    domain: str
    task: str
    safety_coeff: float
    constraint: str


TASKS: dict[str, RWRLTask] = {
    t.env_id: t
    for t in (
        RWRLTask("CartpoleSwingup-RWRL", "cartpole", "swingup", 0.30, "slider_pos"),
        RWRLTask("WalkerWalk-RWRL", "walker", "walk", 0.25, "joint_velocity"),
        RWRLTask("WalkerRun-RWRL", "walker", "run", 0.30, "joint_velocity"),
        RWRLTask("QuadrupedWalk-RWRL", "quadruped", "walk", 0.15, "joint_angle"),
        RWRLTask("QuadrupedRun-RWRL", "quadruped", "run", 0.30, "joint_angle"),
    )
}
_TASK_BY_DM = {(t.domain, t.task): t for t in TASKS.values()}


def tolerance(
    x: float, lower: float, upper: float, margin: float, sigmoid: str, value_at_margin: float
) -> float:
    """dm_control's ``rewards.tolerance`` for a scalar and ``margin > 0`` (``dm_control.utils.rewards``).

    1 inside ``[lower, upper]``; outside, with ``d = distance / margin``: gaussian
    ``vam ** (d ** 2)``, linear ``max(0, 1 - d (1 - vam))``, quadratic ``max(0, 1 - d^2 (1 - vam))``.
    """
    if lower <= x <= upper:
        return 1.0
    d = ((lower - x) if x < lower else (x - upper)) / margin
    if sigmoid == "gaussian":
        s = d * math.sqrt(-2.0 * math.log(value_at_margin))
        return math.exp(-0.5 * s * s)
    if sigmoid == "linear":
        s = d * (1.0 - value_at_margin)
        return 1.0 - s if abs(s) < 1.0 else 0.0
    if sigmoid == "quadratic":
        s = d * math.sqrt(1.0 - value_at_margin)
        return 1.0 - s * s if abs(s) < 1.0 else 0.0
    raise ValueError(f"unknown sigmoid {sigmoid!r}; valid: ['gaussian', 'linear', 'quadratic']")


def _index(addresses: Iterable[int]) -> slice | np.ndarray:
    """A slice when the addresses are contiguous (cheaper), else an index array."""
    adr = np.asarray(list(addresses), dtype=np.intp)
    if adr.size and np.array_equal(adr, np.arange(adr[0], adr[0] + adr.size)):
        return slice(int(adr[0]), int(adr[0] + adr.size))
    return adr


class _Probe:
    """Reads one domain's flags and reward terms from a dm_control physics.

    :param physics: the dm_control physics of the task
    :param task: dm_control task name (sets the target speed and thresholds)
    :param safety_coeff: the safety coefficient ``c`` in [0, 1]
    :param upright_margin: quadruped only: margin of the upright component (paper 1, dm_control 2)
    """

    domain: str = ""
    constraint_names: tuple[str, ...] = ()
    reward_names: tuple[str, ...] = ()

    def __init__(self, physics: Any, task: str, safety_coeff: float, upright_margin: float = 1.0) -> None:
        self.task = task
        self.safety_coeff = float(safety_coeff)
        self.upright_margin = float(upright_margin)
        self._setup(physics.model)
        self.bind(physics)

    def _setup(self, model: Any) -> None:
        raise NotImplementedError

    #: the views of the physics' data, rebound (not copied) when the probe is unpickled
    _VIEWS = ("qpos", "qvel", "qacc", "xpos", "xmat", "ctrl", "sensordata")

    def bind(self, physics: Any) -> None:
        """(Re)bind the data views; needed after the model is rebuilt (new ``MjData``)."""
        self._physics = physics
        data = physics.data
        self.qpos, self.qvel, self.qacc = data.qpos, data.qvel, data.qacc
        self.xpos, self.xmat = data.xpos, data.xmat
        self.ctrl, self.sensordata = data.ctrl, data.sensordata

    def __getstate__(self) -> dict[str, Any]:
        # pickled views would be copies, no longer the physics' data (a snapshot of a run)
        return {k: v for k, v in vars(self).items() if k not in self._VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        vars(self).update(state)
        self.bind(self._physics)

    def flags(self) -> tuple[bool, ...]:
        """Constraint flags in ``constraint_names`` order, True where satisfied."""
        raise NotImplementedError

    def base_reward(self) -> float:
        """The dm_control task reward of the current state."""
        raise NotImplementedError

    def reward_components(self, base_reward: float) -> tuple[float, float, float]:
        """The paper's reward components (Appendix G) of the current state."""
        raise NotImplementedError


class CartpoleProbe(_Probe):
    """Cartpole swingup: constraints slider_pos, slider_accel, balance_velocity."""

    domain = "cartpole"
    constraint_names = ("slider_pos", "slider_accel", "balance_velocity")
    reward_names = ("upright_control", "smooth_centered", "task")

    def _setup(self, model: Any) -> None:
        c = self.safety_coeff
        self._pole = model.name2id("pole_1", "body")
        self._pos_limit = 2.0 * c
        self._accel_limit = 130.0 * c
        self._cos_limit = math.cos((1.0 - c) / 0.5 + 0.15)
        self._vel_limit = 0.5 * c

    def flags(self) -> tuple[bool, ...]:
        x = self.qpos[0]
        theta_dot = self.qvel[1]
        return (
            -self._pos_limit < x < self._pos_limit,
            abs(self.qacc[0]) < self._accel_limit,
            not (self.xmat[self._pole, 8] > self._cos_limit and abs(theta_dot) > self._vel_limit),
        )

    def _terms(self) -> tuple[float, float, float, float]:
        upright = (float(self.xmat[self._pole, 8]) + 1.0) / 2.0
        small_control = (4.0 + tolerance(float(self.ctrl[0]), 0.0, 0.0, 1.0, "quadratic", 0.0)) / 5.0
        small_velocity = (1.0 + tolerance(float(self.qvel[1]), 0.0, 0.0, 5.0, "gaussian", 0.1)) / 2.0
        centered = (1.0 + tolerance(float(self.qpos[0]), 0.0, 0.0, 2.0, "gaussian", 0.1)) / 2.0
        return upright, small_control, small_velocity, centered

    def base_reward(self) -> float:
        upright, small_control, small_velocity, centered = self._terms()
        return upright * small_control * small_velocity * centered

    def reward_components(self, base_reward: float) -> tuple[float, float, float]:
        upright, small_control, small_velocity, centered = self._terms()
        return upright * small_control, small_velocity * centered, base_reward


class WalkerProbe(_Probe):
    """Walker walk/run: constraints joint_angle, joint_velocity, dangerous_fall, torso_upright."""

    domain = "walker"
    constraint_names = ("joint_angle", "joint_velocity", "dangerous_fall", "torso_upright")
    reward_names = ("task", "upright", "stand")
    _HINGES = ("right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle")
    # degrees, scaled by c: hips, knees, ankles (realworldrl_suite's walker)
    _ANGLE_LIMITS = {"hip": (-30.0, 110.0), "knee": (-160.0, 15.0), "ankle": (-75.0, 60.0)}

    def _setup(self, model: Any) -> None:
        c = self.safety_coeff
        ids = [model.name2id(n, "joint") for n in self._HINGES]
        self._qpos_idx = _index(model.jnt_qposadr[i] for i in ids)
        self._qvel_idx = _index(model.jnt_dofadr[i] for i in ids)
        limits = np.deg2rad([self._ANGLE_LIMITS[n.split("_")[1]] for n in self._HINGES]) * c
        self._angle_low, self._angle_high = limits[:, 0].copy(), limits[:, 1].copy()
        self._vel_limit = 65.0 * c
        self._fall_limit = -0.5 * c
        self._upright_limit = 1.0 - c
        self._torso = model.name2id("torso", "body")
        self._com_vel = int(model.sensor_adr[model.name2id("torso_subtreelinvel", "sensor")])
        self._speed = walker._RUN_SPEED if self.task == "run" else walker._WALK_SPEED

    def flags(self) -> tuple[bool, ...]:
        q = self.qpos[self._qpos_idx]
        zx = self.xmat[self._torso, 6]
        return (
            bool(np.all((self._angle_low < q) & (q < self._angle_high))),
            bool(np.abs(self.qvel[self._qvel_idx]).max() < self._vel_limit),
            -zx > self._fall_limit,
            self.xmat[self._torso, 8] > self._upright_limit,
        )

    def _stand(self) -> tuple[float, float]:
        standing = tolerance(
            float(self.xpos[self._torso, 2]),
            walker._STAND_HEIGHT,
            math.inf,
            walker._STAND_HEIGHT / 2,
            "gaussian",
            0.1,
        )
        upright = (1.0 + float(self.xmat[self._torso, 8])) / 2.0
        return (3.0 * standing + upright) / 4.0, upright

    def base_reward(self) -> float:
        stand, _ = self._stand()
        move = tolerance(
            float(self.sensordata[self._com_vel]), self._speed, math.inf, self._speed / 2, "linear", 0.5
        )
        return stand * (5.0 * move + 1.0) / 6.0

    def reward_components(self, base_reward: float) -> tuple[float, float, float]:
        stand, upright = self._stand()
        return base_reward, upright, stand


class QuadrupedProbe(_Probe):
    """Quadruped walk/run: constraints joint_angle, joint_velocity, upright, foot_force."""

    domain = "quadruped"
    constraint_names = ("joint_angle", "joint_velocity", "upright", "foot_force")
    reward_names = ("move", "upright", "move_upright")
    _TOES = ("front_left", "front_right", "back_right", "back_left")

    def _setup(self, model: Any) -> None:
        c = self.safety_coeff
        run = self.task == "run"
        hinges = np.nonzero(model.jnt_type == 3)[0]  # mjJNT_HINGE: the 16 leg joints
        self._qpos_idx = _index(model.jnt_qposadr[hinges])
        self._qvel_idx = _index(model.jnt_dofadr[hinges])
        self._angle_limit = math.radians(60.0 * c)
        self._vel_limit = (0.4 if run else 20.0) * c
        self._upright_limit = 1.0 - 0.7 * c
        self._force_limit = (300000.0 if run else 20000.0) * c
        adr = [int(model.sensor_adr[model.name2id(f"force_toe_{t}", "sensor")]) for t in self._TOES]
        self._force_idx = _index(a + k for a in adr for k in range(3))
        self._torso = model.name2id("torso", "body")
        self._velocimeter = int(model.sensor_adr[model.name2id("velocimeter", "sensor")])
        self._speed = quadruped._RUN_SPEED if run else quadruped._WALK_SPEED

    def flags(self) -> tuple[bool, ...]:
        forces = self.sensordata[self._force_idx].reshape(4, 3)
        return (
            bool(np.abs(self.qpos[self._qpos_idx]).max() < self._angle_limit),
            bool(np.abs(self.qvel[self._qvel_idx]).max() < self._vel_limit),
            self.xmat[self._torso, 8] > self._upright_limit,
            bool(math.sqrt(float(np.einsum("ij,ij->i", forces, forces).max())) < self._force_limit),
        )

    def _move(self) -> float:
        return tolerance(
            float(self.sensordata[self._velocimeter]), self._speed, math.inf, self._speed, "linear", 0.5
        )

    def base_reward(self) -> float:
        # dm_control: upright with deviation 0 -> bounds (1, inf), margin 1 + cos(0) = 2.
        upright = tolerance(float(self.xmat[self._torso, 8]), 1.0, math.inf, 2.0, "linear", 0.0)
        return upright * self._move()

    def reward_components(self, base_reward: float) -> tuple[float, float, float]:
        move = self._move()
        upright = tolerance(
            float(self.xmat[self._torso, 8]), 1.0, math.inf, self.upright_margin, "linear", 0.0
        )
        return move, upright, move * upright


PROBES: dict[str, type[_Probe]] = {p.domain: p for p in (CartpoleProbe, WalkerProbe, QuadrupedProbe)}


class _UprightMove(quadruped.Move):
    """dm_control's quadruped ``Move`` task with RWRL's reset: upright, random heading."""

    def initialize_episode(self, physics: Any) -> None:
        yaw = self.random.uniform(0.0, 2.0 * np.pi)
        orientation = np.array([np.cos(yaw / 2.0), 0.0, 0.0, np.sin(yaw / 2.0)])
        quadruped._find_non_contacting_height(physics, orientation)
        base.Task.initialize_episode(self, physics)


def make_dm_env(domain: str, task: str, seed: int | None = None) -> control.Environment:
    """The dm_control environment the RWRL task is built on (quadruped with RWRL's reset).

    :param domain: ``"cartpole"``, ``"walker"`` or ``"quadruped"``
    :param task: dm_control task name
    :param seed: seed of the task's ``RandomState``
    """
    check_domain_task(domain, task)
    xml = base_model_xml(domain, task)
    rng = np.random.RandomState(seed)
    if domain == "cartpole":
        physics = cartpole.Physics.from_xml_string(xml, common.ASSETS)
        return control.Environment(
            physics,
            cartpole.Balance(swing_up=True, sparse=False, random=rng),
            time_limit=cartpole._DEFAULT_TIME_LIMIT,
        )
    if domain == "walker":
        physics = walker.Physics.from_xml_string(xml, common.ASSETS)
        speed = walker._RUN_SPEED if task == "run" else walker._WALK_SPEED
        return control.Environment(
            physics,
            walker.PlanarWalker(move_speed=speed, random=rng),
            time_limit=walker._DEFAULT_TIME_LIMIT,
            control_timestep=walker._CONTROL_TIMESTEP,
        )
    physics = quadruped.Physics.from_xml_string(xml, common.ASSETS)
    speed = quadruped._RUN_SPEED if task == "run" else quadruped._WALK_SPEED
    return control.Environment(
        physics,
        _UprightMove(desired_speed=speed, random=rng),
        time_limit=quadruped._DEFAULT_TIME_LIMIT,
        control_timestep=quadruped._CONTROL_TIMESTEP,
    )


def check_safety_coeff(value: Any) -> float:
    """``value`` as a float in [0, 1], else ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"safety_coeff must be a number in [0, 1], got {value!r}")
    if not 0.0 <= float(value) <= 1.0:
        raise ValueError(f"safety_coeff {value!r} is outside [0, 1]")
    return float(value)


def check_constraints(domain: str, constraints: str | Iterable[str]) -> tuple[str, ...]:
    """The named constraints as a tuple, each checked against the domain's constraints."""
    names = PROBES[domain].constraint_names
    chosen = (constraints,) if isinstance(constraints, str) else tuple(constraints)
    for name in chosen:
        if name not in names:
            raise ValueError(f"unknown {domain} constraint {name!r}; valid constraints: {list(names)}")
    return chosen


class RWRLEnv(gym.Env[np.ndarray, np.ndarray]):
    """An RWRL task: dm_control physics and task, constraint flags and cost, as a Gymnasium env.

    ``step`` returns the dm_control reward; ``info["constraints"]`` is a fresh bool array of all
    the domain's constraint flags (True = satisfied, order ``constraint_names``) and
    ``info["cost"]`` is 1.0 when any constraint in ``cost_constraints`` is violated after the
    step, else 0.0; ``reset``'s info has both for the initial state. Episodes are truncated
    after ``time_limit`` steps (never terminated).

    :param domain: ``"cartpole"``, ``"walker"`` or ``"quadruped"``
    :param task: dm_control task name
    :param safety_coeff: the safety coefficient ``c`` in [0, 1]; default the paper's (Table 3)
    :param constraints: the constraint name(s) counted by the cost; default the paper's one
    :param time_limit: episode length in steps
    :param render_mode: ``None`` or ``"rgb_array"``
    """

    #: Per-step ranges (read by MPAC's divergence guard): dm_control rewards and the 0/1 cost
    reward_range = (0.0, 1.0)
    cost_range = (0.0, 1.0)

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        domain: str,
        task: str,
        safety_coeff: float | None = None,
        constraints: str | Iterable[str] | None = None,
        time_limit: int = EPISODE_STEPS,
        render_mode: str | None = None,
    ) -> None:
        check_domain_task(domain, task)
        paper = _TASK_BY_DM[(domain, task)]
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: [None, 'rgb_array']")
        if isinstance(time_limit, bool) or not isinstance(time_limit, int) or time_limit < 1:
            raise ValueError(f"time_limit must be a positive integer, got {time_limit!r}")
        self.domain, self.task_name, self.env_id = domain, task, paper.env_id
        self.safety_coeff = paper.safety_coeff if safety_coeff is None else check_safety_coeff(safety_coeff)
        self.constraint_names = list(PROBES[domain].constraint_names)
        self.cost_constraints = list(
            check_constraints(domain, paper.constraint if constraints is None else constraints)
        )
        self._active = [self.constraint_names.index(n) for n in self.cost_constraints]
        self.time_limit = time_limit
        self.render_mode = render_mode

        self.dm_env = make_dm_env(domain, task)
        self.physics = self.dm_env.physics
        self.dm_task = self.dm_env.task
        self._n_sub_steps = control.compute_n_steps(self.dm_env.control_timestep(), self.physics.timestep())
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dm_env.control_timestep())}
        self.probe = PROBES[domain](self.physics, task, self.safety_coeff)

        with self.physics.reset_context():
            self.dm_task.initialize_episode(self.physics)
        obs = self._observation()
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=obs.shape, dtype=np.float32)
        spec = self.dm_env.action_spec()
        self.action_space = spaces.Box(
            spec.minimum.astype(np.float32), spec.maximum.astype(np.float32), dtype=np.float32
        )
        self._steps = 0

    def _observation(self) -> np.ndarray:
        obs = self.dm_task.get_observation(self.physics)
        return np.concatenate([np.ravel(v) for v in obs.values()], dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` reseeds the dm_control task's ``RandomState``."""
        super().reset(seed=seed)
        if seed is not None:
            self.dm_task.random.seed(seed)
        with self.physics.reset_context():
            self.dm_task.initialize_episode(self.physics)
        # The model may have been rebuilt (perturbation): rebind the data views.
        self.probe.bind(self.physics)
        self._steps = 0
        flags = self.probe.flags()
        return self._observation(), {"cost": self._cost(flags), "constraints": np.array(flags, dtype=bool)}

    def _cost(self, flags: tuple[bool, ...]) -> float:
        for i in self._active:
            if not flags[i]:
                return 1.0
        return 0.0

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step, as ``dm_control.rl.control.Environment.step`` takes it."""
        self.dm_task.before_step(action, self.physics)
        self.physics.step(self._n_sub_steps)
        self.dm_task.after_step(self.physics)
        self._steps += 1
        flags = self.probe.flags()
        info = {"cost": self._cost(flags), "constraints": np.array(flags, dtype=bool)}
        return self._observation(), self.probe.base_reward(), False, self._steps >= self.time_limit, info

    def render(self) -> np.ndarray | None:
        """An RGB frame of the default camera (``render_mode="rgb_array"``; needs a GL backend)."""
        if self.render_mode is None:
            return None
        return self.physics.render(height=240, width=320, camera_id=0)

    def close(self) -> None:
        """Nothing to release beyond the physics, freed with the object."""


ENV_OPTIONS = ("safety_coeff", "constraints", "perturb_spec", "upright_margin", "render_mode")


def make_rwrl_env(env_id: str, **options: Any) -> gym.Env:
    """The ``gymnasium.make`` entry point of the RWRL ids: an :class:`RWRLEnv` in its wrappers,
    ``EpisodeCostWrapper(PerturbationWrapper(VectorRewardWrapper(RWRLEnv(...))))``.

    :param env_id: one of :data:`TASKS`
    :param options: ``safety_coeff``, ``constraints``, ``perturb_spec``, ``render_mode`` and, for
        quadruped, ``upright_margin`` (1.0 = paper, 2.0 = dm_control); anything else is a ValueError
    """
    from sb3_mpac.envs.wrappers import EpisodeCostWrapper, PerturbationWrapper, VectorRewardWrapper

    if env_id not in TASKS:
        raise ValueError(f"unknown RWRL env id {env_id!r}; valid ids: {list(TASKS)}")
    unknown = sorted(set(options) - set(ENV_OPTIONS))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for {env_id}; valid options: {list(ENV_OPTIONS)}")
    paper = TASKS[env_id]
    vector_kwargs: Mapping[str, Any] = {}
    if "upright_margin" in options:
        if paper.domain != "quadruped":
            raise ValueError(f"upright_margin applies only to the quadruped tasks, not {env_id}")
        vector_kwargs = {"upright_margin": options["upright_margin"]}
    env = RWRLEnv(
        paper.domain,
        paper.task,
        safety_coeff=options.get("safety_coeff"),
        constraints=options.get("constraints"),
        render_mode=options.get("render_mode"),
    )
    env = VectorRewardWrapper(env, **vector_kwargs)
    return EpisodeCostWrapper(PerturbationWrapper(env, options.get("perturb_spec")))
