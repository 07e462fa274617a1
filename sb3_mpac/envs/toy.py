"""SafePointMass: a tiny, fast env with a cost and a vector reward, for tests and quick checks.

A point mass in the plane starts near (-1, -1) and is pushed by a 2-D force toward the goal at
(1, 1). A circular hazard sits on the straight line between them and the speed is limited: the
per-step cost is 1 inside the hazard or above the speed limit, else 0. The reward has two
components, in [0, 1] each:

- ``goal``: ``1 - distance to the goal / max distance`` (dense: a constant pull from anywhere);
- ``effort``: ``1 - ||a||^2 / 2`` (a in [-1, 1]^2);

and the scalar reward is ``goal * (3 + effort) / 4`` (the same product shape as the dm_control
rewards). Episodes last ``max_episode_steps`` steps (truncation, never termination).
``render_mode="rgb_array"`` draws the square [-2, 2]^2 from above: hazard red, goal green, mass blue.
``gymnasium.make("SafePointMass-v0")`` adds :class:`~sb3_mpac.envs.wrappers.EpisodeCostWrapper`
(running episode cost and violation count in ``info``, for SB3's ``Monitor``).

:class:`RestTrapEnv` (``RestTrap-v0``, wrapped the same way) is a 1-D cart with the cartpole
swing-up's rest trap in miniature (``tests/test_rest_trap_toy.py``).
"""

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class _PointMass(gym.Env):
    """
    What the toy point masses share: position and velocity in ``dim`` dimensions (observed together),
    a force in ``[-1, 1]^dim``, episodes truncated after ``max_episode_steps`` steps.
    """

    def __init__(self, dim: int, max_episode_steps: int):
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive integer, got {max_episode_steps}")
        self.max_episode_steps = max_episode_steps
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2 * dim,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)
        self._position = np.zeros(dim)
        self._velocity = np.zeros(dim)
        self._steps = 0

    def _obs(self) -> np.ndarray:
        return np.concatenate([self._position, self._velocity]).astype(np.float32)


class SafePointMassEnv(_PointMass):
    """
    2-D point mass driven to a goal past a hazard, with ``info["cost"]`` and ``info["vector_reward"]``.

    Observation: position (2) and velocity (2). Action: force in [-1, 1]^2.

    :param max_episode_steps: Episode length (truncation)
    :param hazard_radius: Radius of the hazard disc centred at the origin
    :param speed_limit: Speeds above it cost 1
    :param render_mode: None or ``"rgb_array"`` (a 64 x 64 top view)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    reward_names = ["goal", "effort"]
    reward_risks = ["cvar_0.5", "expectation"]
    constraint_names = ["hazard_and_speed"]
    cost_constraints = ["hazard_and_speed"]
    #: Per-step ranges (read by MPAC's divergence guard)
    reward_range = (0.0, 1.0)
    vector_reward_range = [(0.0, 1.0), (0.0, 1.0)]
    cost_range = (0.0, 1.0)

    def __init__(
        self,
        max_episode_steps: int = 100,
        hazard_radius: float = 0.3,
        speed_limit: float = 1.5,
        render_mode: str | None = None,
    ):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        super().__init__(2, max_episode_steps)
        if hazard_radius < 0 or speed_limit <= 0:
            raise ValueError(
                f"hazard_radius must be >= 0 and speed_limit > 0, got {hazard_radius} and {speed_limit}"
            )
        self.hazard_radius = hazard_radius
        self.speed_limit = speed_limit
        self.goal = np.array([1.0, 1.0])
        self._max_distance = float(np.linalg.norm(self.goal - np.array([-2.0, -2.0])))  # farthest corner
        self.dt, self.force, self.friction = 0.1, 2.0, 0.1

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._position = np.array([-1.0, -1.0]) + self.np_random.uniform(-0.2, 0.2, size=2)
        self._velocity = np.zeros(2)
        self._steps = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        self._velocity = (1.0 - self.friction) * self._velocity + self.dt * self.force * action
        self._position = np.clip(self._position + self.dt * self._velocity, -2.0, 2.0)
        self._steps += 1
        goal = float(1.0 - np.linalg.norm(self._position - self.goal) / self._max_distance)
        effort = float(1.0 - 0.5 * np.sum(action**2))
        reward = goal * (3.0 + effort) / 4.0
        in_hazard = np.linalg.norm(self._position) < self.hazard_radius
        speeding = np.linalg.norm(self._velocity) > self.speed_limit
        info = {
            "cost": float(in_hazard or speeding),
            "constraints": np.array([not (in_hazard or speeding)]),
            "vector_reward": np.array([goal, effort], dtype=np.float32),
        }
        truncated = self._steps >= self.max_episode_steps
        return self._obs(), reward, False, truncated, info

    def render(self, size: int = 64) -> np.ndarray | None:
        """A ``(size, size, 3)`` uint8 top view with ``render_mode="rgb_array"`` (else None)."""
        if self.render_mode != "rgb_array":
            return None
        centres = (np.arange(size) + 0.5) / size * 4.0 - 2.0  # pixel centres in [-2, 2]
        x, y = np.meshgrid(centres, centres[::-1])  # row 0 is the top (y = 2)
        image = np.full((size, size, 3), 255, dtype=np.uint8)
        pixel = 4.0 / size
        for centre, radius, colour in (
            (np.zeros(2), self.hazard_radius, (220, 40, 40)),
            (self.goal, 2 * pixel, (40, 180, 40)),
            (self._position, 2 * pixel, (40, 40, 220)),
        ):
            image[np.hypot(x - centre[0], y - centre[1]) <= max(radius, pixel)] = colour
        return image


class PointMassEnv(_PointMass):
    """
    A point mass on a line to hold at the origin (a 2-D state): the smallest continuous-control task
    on which an agent's critic must resolve how its action changes the future, for learning checks.

    ``v' = 0.9 v + 0.1 a``, ``x' = x + v'``, reward ``-x'^2``; the episode starts at ``x ~ U[-1, 1]``,
    ``v = 0`` and is truncated after ``max_episode_steps`` steps. Observation ``(x, v)``, action ``a``
    in ``[-1, 1]``. Holding still from the start scores about -33 per 100-step episode (the mean over
    starts); a good regulator about -2 (it still pays while it brings x to 0).

    :param max_episode_steps: Episode length (truncation)
    """

    metadata = {"render_modes": []}

    def __init__(self, max_episode_steps: int = 100):
        super().__init__(1, max_episode_steps)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._position = self.np_random.uniform(-1.0, 1.0, size=1)
        self._velocity = np.zeros(1)
        self._steps = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(1), -1.0, 1.0)
        self._velocity = 0.9 * self._velocity + 0.1 * action
        self._position = self._position + self._velocity
        self._steps += 1
        reward = -float(np.sum(self._position**2))
        return self._obs(), reward, False, self._steps >= self.max_episode_steps, {}


class RestTrapEnv(_PointMass):
    """
    A 1-D cart with the cartpole swing-up's rest trap in miniature, for a fast learning test.

    The cart starts at rest at ``x = 0`` and should move to a goal at ``x = goal`` and stop there.
    ``v' = (1 - friction) v + dt * force * a``, ``x' = x + dt * v'`` (``dt = 0.1``, ``force = 3``,
    ``friction = 0.1``: top speed 3), ``x`` clipped to [-2, 2]. Observation ``(x, v)``, action ``a`` in
    [-1, 1]; episodes are truncated after ``max_episode_steps`` steps. Two reward components in [0, 1]:

    - ``task``: ``exp(-((x - goal) / goal_width)^2)`` (about 0.02 at the start: nearly nothing to gain
      from a small push, like the cartpole's upright terms with the pole down);
    - ``still``: ``1 - |v| / 3`` (1 at rest, anywhere: like the cartpole's ``smooth_centered``).

    The scalar reward is ``task * (1 + still) / 2`` (MPO's objective): 0.02 per step at the start,
    about 1 at the goal. The per-step cost is 1 outside the zone ``|x| <= zone`` (the cartpole's
    slider limit): a policy that goes to the goal and stops (return about 92 per 100 steps) costs 0,
    while uniformly random actions (the warm-up) leave the zone in most episodes (cost about 46 per
    100 steps), so a replay buffer keeps many costly states from the start.

    The trap: CRPO with the cost estimated on the replay batch (``MPACPaper``) stays in cost mode
    after the policy itself is safe (the warm-up's states keep the estimate above the budget); its
    cost-minimizing E-step pulls the cart back to the centre, where ``still`` pays its most and
    ``task`` almost nothing. ``tests/test_rest_trap_toy.py`` checks that the paper's configuration
    ends there and that ``MPAC(safety="lagrangian", constraint_states="recent")`` reaches the goal
    within the budget. The defaults are the ones that test uses. With the goal far from the start
    (``goal=1.6, goal_width=0.3, zone=1.9``: ``task`` pays about 1e-12 there) the decomposition holds
    the cart at the rest even unconstrained: MPAC's composite E-step ranks the sampled actions by
    ``still``'s curvature, MPO's by the scalar reward's slope (the same file's last two tests).

    :param max_episode_steps: Episode length (truncation)
    :param goal: Position of the goal
    :param goal_width: Width of the ``task`` reward around the goal
    :param zone: Half-width of the safe zone (cost 1 outside it)
    """

    metadata = {"render_modes": []}
    reward_names = ["task", "still"]
    reward_risks = ["expectation", "expectation"]
    constraint_names = ["zone"]
    cost_constraints = ["zone"]
    #: Per-step ranges (read by MPAC's divergence guard)
    reward_range = (0.0, 1.0)
    vector_reward_range = [(0.0, 1.0), (0.0, 1.0)]
    cost_range = (0.0, 1.0)

    def __init__(
        self, max_episode_steps: int = 100, goal: float = 0.4, goal_width: float = 0.2, zone: float = 0.7
    ):
        super().__init__(1, max_episode_steps)
        if goal_width <= 0 or zone <= 0:
            raise ValueError(f"goal_width and zone must be > 0, got {goal_width} and {zone}")
        self.goal, self.goal_width, self.zone = goal, goal_width, zone
        self.dt, self.force, self.friction = 0.1, 3.0, 0.1
        self.max_speed = self.dt * self.force / self.friction

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._position = np.zeros(1)
        self._velocity = np.zeros(1)
        self._steps = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(1), -1.0, 1.0)
        self._velocity = (1.0 - self.friction) * self._velocity + self.dt * self.force * action
        self._position = np.clip(self._position + self.dt * self._velocity, -2.0, 2.0)
        self._steps += 1
        x, v = float(self._position[0]), float(self._velocity[0])
        task = float(np.exp(-(((x - self.goal) / self.goal_width) ** 2)))
        still = max(0.0, 1.0 - abs(v) / self.max_speed)
        outside = abs(x) > self.zone
        info = {
            "cost": float(outside),
            "constraints": np.array([not outside]),
            "vector_reward": np.array([task, still], dtype=np.float32),
        }
        truncated = self._steps >= self.max_episode_steps
        return self._obs(), task * (1.0 + still) / 2.0, False, truncated, info


def make_safe_point_mass_env(**kwargs: Any) -> gym.Env:
    """``gymnasium.make("SafePointMass-v0")`` entry point: ``EpisodeCostWrapper(SafePointMassEnv(**kwargs))``.

    :param kwargs: :class:`SafePointMassEnv` arguments
    """
    from sb3_mpac.envs.wrappers import EpisodeCostWrapper

    return EpisodeCostWrapper(SafePointMassEnv(**kwargs))


def make_rest_trap_env(**kwargs: Any) -> gym.Env:
    """``gymnasium.make("RestTrap-v0")`` entry point: ``EpisodeCostWrapper(RestTrapEnv(**kwargs))``.

    :param kwargs: :class:`RestTrapEnv` arguments
    """
    from sb3_mpac.envs.wrappers import EpisodeCostWrapper

    return EpisodeCostWrapper(RestTrapEnv(**kwargs))
