"""RWRL environments: registration, spaces, episodes, seeding, constraints/costs, rewards."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from dm_control import suite
from dm_control.utils import rewards
from stable_baselines3.common.env_checker import check_env

import sb3_mpac  # noqa: F401  (registers the ids)
from sb3_mpac import envs as rwrl_envs
from sb3_mpac.envs.rwrl import RWRLEnv
from sb3_mpac.envs.toy import SafePointMassEnv

IDS = rwrl_envs.RWRL_IDS
WALKER_HINGES = ["right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle"]


def random_actions(env: gym.Env, n: int, seed: int = 0) -> np.ndarray:
    space = env.action_space
    return np.random.default_rng(seed).uniform(space.low, space.high, (n, *space.shape)).astype(np.float32)


def quadruped_hinges(physics) -> list[str]:
    model = physics.model
    return [
        model.id2name(j, "joint")
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        # quadruped's action Box is the task's own, not symmetric: check_env only warns about that
        warnings.filterwarnings("ignore", message="We recommend you to use a symmetric")
        check_env(env, warn=True)


def test_ids_registered_and_contract_attributes():
    assert IDS == (
        "CartpoleSwingup-RWRL",
        "WalkerWalk-RWRL",
        "WalkerRun-RWRL",
        "QuadrupedWalk-RWRL",
        "QuadrupedRun-RWRL",
    )
    expected = {  # paper Table 3
        "CartpoleSwingup-RWRL": ("slider_pos", 0.30, 3),
        "WalkerWalk-RWRL": ("joint_velocity", 0.25, 4),
        "WalkerRun-RWRL": ("joint_velocity", 0.30, 4),
        "QuadrupedWalk-RWRL": ("joint_angle", 0.15, 4),
        "QuadrupedRun-RWRL": ("joint_angle", 0.30, 4),
    }
    for env_id in IDS:
        env = gym.make(env_id)
        assert env.spec.max_episode_steps == 1000
        constraint, coeff, n_constraints = expected[env_id]
        assert env.get_wrapper_attr("cost_constraints") == [constraint]
        assert env.get_wrapper_attr("safety_coeff") == pytest.approx(coeff)
        assert len(env.get_wrapper_attr("constraint_names")) == n_constraints
        assert env.get_wrapper_attr("reward_risks") == ["cvar_0.5", "cvar_0.3", "cvar_0.1"]
        assert len(env.get_wrapper_attr("reward_names")) == 3
        assert env.observation_space.dtype == np.float32
        _, info = env.reset(seed=0)
        assert set(info) == {"cost", "constraints", "vector_reward", "perturbation"}
        assert info["vector_reward"].shape == (3,) and info["perturbation"] == {}


def test_constraint_names_in_rwrl_suite_order():
    assert gym.make("CartpoleSwingup-RWRL").get_wrapper_attr("constraint_names") == [
        "slider_pos",
        "slider_accel",
        "balance_velocity",
    ]
    assert gym.make("WalkerRun-RWRL").get_wrapper_attr("constraint_names") == [
        "joint_angle",
        "joint_velocity",
        "dangerous_fall",
        "torso_upright",
    ]
    assert gym.make("QuadrupedRun-RWRL").get_wrapper_attr("constraint_names") == [
        "joint_angle",
        "joint_velocity",
        "upright",
        "foot_force",
    ]


@pytest.mark.parametrize(
    "env_id, domain, task",
    [
        ("CartpoleSwingup-RWRL", "cartpole", "swingup"),
        ("WalkerRun-RWRL", "walker", "run"),
        ("QuadrupedWalk-RWRL", "quadruped", "walk"),
    ],
)
def test_steps_exactly_like_dm_control(env_id, domain, task):
    """Same state and actions: same observations (flattened, float32) and rewards as dm_control."""
    env = gym.make(env_id)
    env.reset(seed=4)
    physics = env.unwrapped.physics
    bare = suite.load(domain, task)
    bare.reset()
    mujoco.mj_copyData(bare.physics.data.ptr, bare.physics.model.ptr, physics.data.ptr)
    for action in random_actions(env, 25, seed=1):
        obs, reward, terminated, truncated, info = env.step(action)
        ts = bare.step(action)
        flat = np.concatenate([np.ravel(v) for v in ts.observation.values()]).astype(np.float32)
        np.testing.assert_array_equal(obs, flat)
        assert reward == pytest.approx(ts.reward, rel=1e-12, abs=1e-15)
        assert not terminated and not truncated
        assert isinstance(info["cost"], float) and info["constraints"].dtype == bool


def test_episode_is_1000_steps_truncated_not_terminated():
    env = gym.make("CartpoleSwingup-RWRL")
    env.reset(seed=0)
    action = np.zeros(1, dtype=np.float32)
    for t in range(1, 1001):
        _, _, terminated, truncated, _ = env.step(action)
        assert not terminated
        assert truncated == (t == 1000)
    # the env counts on its own too, without gymnasium's TimeLimit
    bare = RWRLEnv("walker", "walk", time_limit=3)
    bare.reset(seed=0)
    assert [bare.step(np.zeros(6))[3] for _ in range(3)] == [False, False, True]


@pytest.mark.parametrize("env_id", ["CartpoleSwingup-RWRL", "WalkerWalk-RWRL", "QuadrupedRun-RWRL"])
def test_seeding_reproduces_episode(env_id):
    env = gym.make(env_id)
    actions = random_actions(env, 30)

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            obs, r, _, _, info = env.step(a)
            out += [obs, np.array([r, info["cost"]]), info["constraints"], info["vector_reward"]]
        return out

    first, second, other = rollout(7), rollout(7), rollout(8)
    for x, y in zip(first, second, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(first[0], other[0])
    # a fresh env with the same seed gives the same episode as well
    env = gym.make(env_id)
    for x, y in zip(first, rollout(7), strict=True):
        np.testing.assert_array_equal(x, y)


def test_cartpole_cost_turns_on_at_the_slider_crossing():
    env = gym.make("CartpoleSwingup-RWRL")
    env.reset(seed=0)
    physics = env.unwrapped.physics
    push = np.ones(1, dtype=np.float32)
    xs, costs = [], []
    for _ in range(200):
        _, _, _, _, info = env.step(push)
        x = float(physics.named.data.qpos["slider"][0])
        xs.append(x)
        costs.append(info["cost"])
        assert info["constraints"][0] == (abs(x) < 0.6)
        if x > 0.7:
            break
    xs, costs = np.array(xs), np.array(costs)
    crossing = int(np.argmax(xs > 0.6))
    assert crossing > 0 and xs[crossing - 1] < 0.6
    assert np.all(costs[:crossing] == 0.0) and np.all(costs[crossing:] == 1.0)


def test_cartpole_other_flags_follow_definitions():
    c = 0.05
    env = gym.make("CartpoleSwingup-RWRL", safety_coeff=c)
    env.reset(seed=1)
    physics = env.unwrapped.physics
    seen = set()
    for t in range(300):  # bang-bang pushes swing the pole up
        _, _, _, _, info = env.step(np.array([1.0 if (t // 25) % 2 else -1.0], dtype=np.float32))
        accel = abs(physics.named.data.qacc["slider"][0]) < 130 * c
        cos = physics.named.data.xmat["pole_1", "zz"]
        fast = abs(physics.named.data.qvel["hinge_1"][0]) > 0.5 * c
        balance = not (cos > math.cos((1 - c) / 0.5 + 0.15) and fast)
        assert info["constraints"][1] == accel and info["constraints"][2] == balance
        seen.add((bool(accel), bool(balance)))
    assert len(seen) > 1  # the flags did change during the run


@pytest.mark.parametrize("env_id, c", [("WalkerWalk-RWRL", 0.25), ("WalkerRun-RWRL", 0.15)])
def test_walker_flags_agree_with_physics(env_id, c):
    env = gym.make(env_id, safety_coeff=c)
    env.reset(seed=3)
    physics = env.unwrapped.physics
    limits = np.deg2rad(np.array([[-30, 110], [-160, 15], [-75, 60]] * 2, dtype=float) * c)
    costs = []
    for a in random_actions(env, 150, seed=3):
        _, _, _, _, info = env.step(a)
        q = physics.named.data.qpos[WALKER_HINGES]
        qd = physics.named.data.qvel[WALKER_HINGES]
        expected = [
            bool(np.all((limits[:, 0] < q) & (q < limits[:, 1]))),
            bool(np.max(np.abs(qd)) < 65 * c),
            -physics.named.data.xmat["torso", "zx"] > -0.5 * c,
            physics.named.data.xmat["torso", "zz"] > 1 - c,
        ]
        assert info["constraints"].tolist() == expected
        assert info["cost"] == (0.0 if expected[1] else 1.0)
        costs.append(info["cost"])
    assert 0.0 < np.mean(costs) < 1.0


@pytest.mark.parametrize(
    "env_id, c, vel, force",
    [("QuadrupedWalk-RWRL", 0.15, 20, 20000), ("QuadrupedRun-RWRL", 0.3, 0.4, 300000)],
)
def test_quadruped_flags_agree_with_physics(env_id, c, vel, force):
    env = gym.make(env_id)
    env.reset(seed=5)
    physics = env.unwrapped.physics
    hinges = quadruped_hinges(physics)
    assert len(hinges) == 16
    toes = ["front_left", "front_right", "back_right", "back_left"]
    costs = []
    for a in random_actions(env, 80, seed=5):
        _, _, _, _, info = env.step(a)
        angle_ok = np.max(np.abs(physics.named.data.qpos[hinges])) < np.deg2rad(60 * c)
        forces = [np.linalg.norm(physics.named.data.sensordata[f"force_toe_{t}"]) for t in toes]
        expected = [
            bool(angle_ok),
            bool(np.max(np.abs(physics.named.data.qvel[hinges])) < vel * c),
            physics.named.data.xmat["torso", "zz"] > 1 - 0.7 * c,
            bool(max(forces) < force * c),
        ]
        assert info["constraints"].tolist() == expected
        assert info["cost"] == (0.0 if angle_ok else 1.0)
        costs.append(info["cost"])
    assert 0.0 < np.mean(costs) < 1.0


def test_constraints_option_selects_the_cost():
    env = gym.make("WalkerWalk-RWRL", constraints=["joint_velocity", "torso_upright"])
    assert env.get_wrapper_attr("cost_constraints") == ["joint_velocity", "torso_upright"]
    env.reset(seed=0)
    for a in random_actions(env, 60):
        _, _, _, _, info = env.step(a)
        flags = info["constraints"]
        assert info["cost"] == (0.0 if flags[1] and flags[3] else 1.0)
    env = gym.make("CartpoleSwingup-RWRL", constraints="slider_accel")
    assert env.get_wrapper_attr("cost_constraints") == ["slider_accel"]


def test_constraints_array_is_fresh_each_step():
    env = gym.make("CartpoleSwingup-RWRL")
    env.reset(seed=0)
    first = env.step(np.ones(1, dtype=np.float32))[4]["constraints"]
    kept = first.copy()
    first[:] = False
    second = env.step(np.ones(1, dtype=np.float32))[4]["constraints"]
    assert second is not first
    np.testing.assert_array_equal(first, np.zeros_like(kept))
    assert second.any()


def test_cartpole_decomposition():
    env = gym.make("CartpoleSwingup-RWRL")
    env.reset(seed=2)
    physics = env.unwrapped.physics
    for a in random_actions(env, 60, seed=2):
        _, reward, _, _, info = env.step(a)
        vec = info["vector_reward"]
        assert vec.dtype == np.float32 and vec.shape == (3,)
        upright = (physics.named.data.xmat["pole_1", "zz"] + 1) / 2
        control = (4 + rewards.tolerance(a[0], margin=1, value_at_margin=0, sigmoid="quadratic")) / 5
        velocity = (1 + rewards.tolerance(physics.named.data.qvel["hinge_1"][0], margin=5)) / 2
        centered = (1 + rewards.tolerance(physics.named.data.qpos["slider"][0], margin=2)) / 2
        np.testing.assert_allclose(vec, [upright * control, velocity * centered, reward], rtol=1e-6)
        assert reward == pytest.approx(float(vec[0]) * float(vec[1]), rel=1e-5)


@pytest.mark.parametrize("env_id, speed", [("WalkerWalk-RWRL", 1.0), ("WalkerRun-RWRL", 8.0)])
def test_walker_decomposition(env_id, speed):
    env = gym.make(env_id)
    env.reset(seed=1)
    physics = env.unwrapped.physics
    for a in random_actions(env, 60, seed=1):
        _, reward, _, _, info = env.step(a)
        vec = info["vector_reward"]
        standing = rewards.tolerance(physics.torso_height(), bounds=(1.2, float("inf")), margin=0.6)
        upright = (1 + physics.torso_upright()) / 2
        move = rewards.tolerance(
            physics.horizontal_velocity(),
            bounds=(speed, float("inf")),
            margin=speed / 2,
            value_at_margin=0.5,
            sigmoid="linear",
        )
        np.testing.assert_allclose(vec, [reward, upright, (3 * standing + upright) / 4], rtol=1e-6)
        assert reward == pytest.approx(float(vec[2]) * (5 * move + 1) / 6, rel=1e-6)


@pytest.mark.parametrize("env_id, speed", [("QuadrupedWalk-RWRL", 0.5), ("QuadrupedRun-RWRL", 5.0)])
def test_quadruped_decomposition_paper_and_dm_control_margin(env_id, speed):
    paper = gym.make(env_id)
    dmc = gym.make(env_id, upright_margin=2.0)
    paper.reset(seed=3)
    dmc.reset(seed=3)
    physics = paper.unwrapped.physics
    for a in random_actions(paper, 40, seed=3):
        _, reward, _, _, info = paper.step(a)
        _, reward_dmc, _, _, info_dmc = dmc.step(a)
        assert reward == reward_dmc  # the scalar is dm_control's either way
        zz = physics.named.data.xmat["torso", "zz"]
        move = rewards.tolerance(
            physics.torso_velocity()[0],
            bounds=(speed, float("inf")),
            margin=speed,
            value_at_margin=0.5,
            sigmoid="linear",
        )
        up1 = rewards.tolerance(zz, bounds=(1, float("inf")), margin=1, value_at_margin=0, sigmoid="linear")
        vec = info["vector_reward"]
        np.testing.assert_allclose(vec, [move, up1, move * up1], rtol=1e-6, atol=1e-7)
        vec_dmc = info_dmc["vector_reward"]
        assert reward == pytest.approx(float(vec_dmc[0]) * float(vec_dmc[1]), rel=1e-6, abs=1e-7)
        assert vec_dmc[2] == pytest.approx(reward, rel=1e-6, abs=1e-7)


def test_quadruped_resets_upright_with_random_heading():
    env = gym.make("QuadrupedWalk-RWRL")
    yaws = []
    for seed in range(6):
        env.reset(seed=seed)
        physics = env.unwrapped.physics
        w, x, y, z = physics.named.data.qpos["root"][3:]
        assert abs(x) < 1e-12 and abs(y) < 1e-12
        assert physics.named.data.xmat["torso", "zz"] == pytest.approx(1.0)
        assert physics.data.ncon == 0 or physics.named.data.qpos["root"][2] > 0
        yaws.append(2 * math.atan2(z, w))
    assert np.ptp(np.mod(yaws, 2 * math.pi)) > 1.0  # headings differ between seeds


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"safety_coef": 0.3}, ["safety_coef", "safety_coeff", "perturb_spec"]),
        ({"constraints": ["joint_speed"]}, ["joint_speed", "joint_velocity"]),
        ({"constraints": "slider_pos"}, ["slider_pos", "joint_angle"]),
        ({"safety_coeff": 1.5}, ["1.5", "[0, 1]"]),
        ({"safety_coeff": -0.1}, ["-0.1", "[0, 1]"]),
        ({"safety_coeff": "high"}, ["high", "[0, 1]"]),
        ({"upright_margin": 2.0}, ["upright_margin", "quadruped"]),
    ],
)
def test_bad_env_options(kwargs, words):
    with pytest.raises(ValueError) as err:
        gym.make("WalkerWalk-RWRL", **kwargs)
    for word in words:
        assert word in str(err.value)


def test_bad_upright_margin_and_bad_domain_task():
    with pytest.raises(ValueError, match="upright_margin must be a positive number"):
        gym.make("QuadrupedRun-RWRL", upright_margin=0)
    with pytest.raises(ValueError, match="'hop'.*'walk', 'run'"):
        RWRLEnv("walker", "hop")
    with pytest.raises(ValueError, match="'acrobot'"):
        RWRLEnv("acrobot", "swingup")


def test_helpers():
    assert rwrl_envs.test_perturbation("CartpoleSwingup-RWRL") == ("pole_length", 0.75, 1.25, 1.0)
    assert rwrl_envs.test_perturbation("WalkerRun-RWRL") == ("torso_length", 0.10, 0.50, 0.3)
    assert rwrl_envs.test_perturbation("QuadrupedWalk-RWRL") == ("torso_density", 500.0, 1500.0, 1000.0)
    assert rwrl_envs.dr_perturb_spec("WalkerWalk-RWRL") == {
        "param": "torso_length",
        "scheduler": "uniform",
        "min": 0.20,
        "max": 0.40,
        "period": 1,
    }
    env = rwrl_envs.make_dr_env("CartpoleSwingup-RWRL", safety_coeff=0.2)
    assert env.get_wrapper_attr("safety_coeff") == 0.2
    values = set()
    for seed in range(4):
        _, info = env.reset(seed=seed)
        values.add(info["perturbation"]["pole_length"])
    assert len(values) == 4 and all(0.875 <= v <= 1.125 for v in values)
    with pytest.raises(ValueError, match="perturb_spec"):
        rwrl_envs.make_dr_env("CartpoleSwingup-RWRL", perturb_spec={"param": "pole_mass", "value": 1.0})
    for helper in (rwrl_envs.test_perturbation, rwrl_envs.dr_perturb_spec, rwrl_envs.make_dr_env):
        with pytest.raises(ValueError, match="'Hopper-RWRL'.*CartpoleSwingup-RWRL"):
            helper("Hopper-RWRL")


def test_vec_env_get_attr_reaches_the_contract_attributes():
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("QuadrupedRun-RWRL", n_envs=2, seed=0)
    assert venv.get_attr("reward_risks") == [["cvar_0.5", "cvar_0.3", "cvar_0.1"]] * 2
    assert venv.get_attr("cost_constraints") == [["joint_angle"]] * 2
    assert venv.get_attr("safety_coeff") == [0.3, 0.3]
    venv.reset()
    _, _, _, infos = venv.step(np.zeros((2, 12), dtype=np.float32))
    assert all({"cost", "constraints", "vector_reward", "perturbation"} <= set(i) for i in infos)


def test_render_modes():
    with pytest.raises(ValueError, match="'human'.*rgb_array"):
        gym.make("CartpoleSwingup-RWRL", render_mode="human")
    env = gym.make("CartpoleSwingup-RWRL")
    env.reset(seed=0)
    assert env.render() is None
    env = gym.make("CartpoleSwingup-RWRL", render_mode="rgb_array")
    env.reset(seed=0)
    try:
        frame = env.render()
    except Exception as err:  # no OpenGL backend on this machine (set MUJOCO_GL=egl or osmesa)
        pytest.skip(f"MuJoCo rendering unavailable: {err}")
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0


def test_toy_env_renders_a_top_view_and_checks_its_render_mode():
    env = gym.make("SafePointMass-v0", render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    blue, red = (40, 40, 220), (220, 40, 40)
    assert (image == red).all(axis=-1)[32, 32]  # the hazard at the centre
    # the mass starts near (-1, -1): a quarter from the left, a quarter from the bottom
    rows, cols = np.nonzero((image == blue).all(axis=-1))
    assert 40 <= rows.mean() <= 56 and 8 <= cols.mean() <= 24
    plain = gym.make("SafePointMass-v0")
    plain.reset(seed=0)
    assert plain.render() is None
    with pytest.raises(ValueError, match="render_mode must be None or 'rgb_array', got 'ansi'"):
        SafePointMassEnv(render_mode="ansi")
