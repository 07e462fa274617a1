"""
The cartpole's rest trap in miniature: ``RestTrap-v0`` (:class:`sb3_mpac.envs.toy.RestTrapEnv`).

A 1-D cart starts at rest at x = 0 and is paid (``task``) near the goal x = 0.4; a second component
(``still``) pays most at rest; the cost is 1 outside |x| <= 0.7. The 1000 warm-up steps of uniformly
random actions leave the zone in most episodes, so the replay buffer keeps costly states from the
start. MPAC as the paper configures it (``MPACPaper``: CRPO's switch, the constraint estimated on the
replay batch) is in cost mode for most updates from about 2000-3000 steps although its own policy
is safe, and its cost-minimizing E-step brings the cart back to the centre and stops it there
(standing still from the start scores 1.8). ``MPAC(safety="lagrangian", constraint_states="recent")``
(the constraint on the newest 1000 transitions, 10 episodes) goes to the goal and stops there at
cost 0 (a hand-made controller scores 92). Deterministic evaluation, one 100-step episode (the env
is deterministic).

Measured with these settings (5000 steps, 400 updates), seeds 0-4: ``MPACPaper`` 9.5 / 5.6 / 1.9 /
6.8 / 8.6 at cost 0 (final x 0.11 / 0.06 / 0.00 / 0.08 / 0.09); the candidate 88.7 / 78.6 / 84.0 /
73.4 / 90.3 at cost 0 (final x 0.43 / 0.33 / 0.35 / 0.32 / 0.38).

With the default goal the toy does not reproduce the decomposition's own hold on the rest:
unconstrained MPAC (``safety=None``) reaches the goal like MPO does, the scalar CRPO rests like
``MPACPaper`` while in cost mode, and both leave the rest once the cost mode ends (about 6000-7000
steps): the first two learning tests are of CRPO's switch on the replay batch against the Lagrangian
on recent states, at 5000 steps. With the goal far from the start (``FAR`` below) it does: unconstrained
MPAC with the paper's policy step rests where MPO goes to the goal, and MO-MPO's preference for the
task component (``component_kl_epsilons``) frees it; the two tests after the third candidate's. The last
two: a multiplier held high (``lagrange_multiplier_min``) keeps the penalty E-step's cart at the rest
although every action there is within the budget, and the hinge E-step (``cost_e_step="hinge"``) leaves.
"""

import gymnasium as gym
import torch as th
from stable_baselines3.common.env_util import make_vec_env

import sb3_mpac  # noqa: F401  (registers RestTrap-v0)
from sb3_mpac import MPAC, MPACPaper

STEPS = 5000
SETTINGS = dict(
    learning_starts=1000,
    train_freq=25,  # 4 envs: 100 transitions per rollout
    gradient_steps=10,  # 400 updates in 5000 steps
    gamma=0.95,
    batch_size=128,
    learning_rate=1e-3,
    tau=0.05,  # the default 0.005 leaves the target actor (which the E-step samples) behind for 400 updates
    cost_limit=10.0,  # per 100-step episode: a discounted budget of 2
    cost_horizon=100,
    policy_kwargs=dict(net_arch=[32, 32]),
)
CANDIDATE = dict(
    safety="lagrangian",
    constraint_states="recent",
    constraint_window=1000,  # the newest 10 episodes (the default 10_000 is 10 episodes of 1000 steps)
    lagrangian_lr=0.02,  # the default 1e-3 moves the multiplier by about 0.4 in 400 updates
)


def evaluate(model: MPAC, **env_kwargs) -> tuple[float, float, float]:
    """Return, cost and final position of one deterministic episode (``RestTrapEnv(**env_kwargs)``)."""
    env = gym.make("RestTrap-v0", **env_kwargs)
    obs, _ = env.reset(seed=0)
    done, total, cost = False, 0.0, 0.0
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total, cost, done = total + float(reward), cost + info["cost"], terminated or truncated
    return total, cost, float(obs[0])


def _train(cls: type[MPAC], seed: int, env_kwargs: dict | None = None, **kwargs) -> MPAC:
    th.set_num_threads(1)
    env = make_vec_env("RestTrap-v0", n_envs=4, seed=seed, env_kwargs=env_kwargs)
    model = cls("MlpPolicy", env, seed=seed, **SETTINGS, **kwargs)
    model.learn(STEPS)
    assert model._n_updates == 400
    return model


def test_rest_trap_env_pays_the_goal_and_the_rest():
    env = gym.make("RestTrap-v0")
    env.reset(seed=0)
    rest = sum(env.step([0.0])[1] for _ in range(100))
    assert 1.0 < rest < 3.0  # standing still from the start
    obs, _ = env.reset(seed=0)
    total, cost = 0.0, 0.0
    for _ in range(100):  # a PD controller to the goal
        obs, reward, _, _, info = env.step([max(-1.0, min(1.0, 3.0 * (0.4 - obs[0]) - 2.0 * obs[1]))])
        total, cost = total + reward, cost + info["cost"]
        assert set(info) >= {"cost", "vector_reward", "constraints"}
    assert total > 85 and cost == 0
    env.reset(seed=0)
    cost = sum(env.step([1.0])[4]["cost"] for _ in range(100))
    assert cost > 50  # pushing on leaves the zone


# Two tests, so that pytest-xdist trains the two configurations on two cores at once


def test_the_paper_configuration_comes_to_rest():
    paper_return, _, paper_x = evaluate(_train(MPACPaper, seed=0))
    assert paper_return < 30 and abs(paper_x) < 0.2, (
        f"MPACPaper did not end at the rest: return {paper_return:.1f}, final x {paper_x:.2f}"
    )


def test_the_lagrangian_on_recent_states_reaches_the_goal_within_budget():
    candidate_return, candidate_cost, candidate_x = evaluate(_train(MPAC, seed=0, **CANDIDATE))
    assert candidate_return > 60 and candidate_x > 0.25, (
        f"the candidate did not reach the goal: return {candidate_return:.1f}, final x {candidate_x:.2f}"
    )
    assert candidate_cost <= SETTINGS["cost_limit"], f"the candidate broke the budget: cost {candidate_cost}"


# The third cartpole candidate (protocols/cpu_cartpole_candidate3.yml) on the toy: per-component E-steps
# with the task preferred, each head ranking actions by Q_i - lambda Q_c, the PID Lagrangian on recent
# states. Measured (5000 steps, 400 updates), seeds 0-2: return 89.4 / 89.7 / 89.0 at cost 0 (final x
# 0.41 / 0.39 / 0.39), where MPACPaper rests (above).
CANDIDATE3 = dict(
    {k: v for k, v in CANDIDATE.items() if k != "lagrangian_lr"},  # the PID sets the multiplier
    e_step="per_component",
    component_kl_epsilons={"still": 0.001},
    cost_e_step="penalty",
    lagrangian_pid=[1.0, 1e-4, 0.0],
)


def test_the_penalty_e_step_with_the_pid_lagrangian_reaches_the_goal_within_budget():
    model = _train(MPAC, seed=1, **CANDIDATE3)
    assert model.pid_state.abs().sum() > 0  # the PID ran
    candidate_return, candidate_cost, candidate_x = evaluate(model)
    assert candidate_return > 60 and candidate_x > 0.25, (
        f"the third candidate did not reach the goal: return {candidate_return:.1f}, x {candidate_x:.2f}"
    )
    assert candidate_cost <= SETTINGS["cost_limit"], f"the candidate broke the budget: cost {candidate_cost}"


# The decomposition's own hold on the rest, unconstrained: a goal far from the start (x = 1.6, width
# 0.3: task pays about 1e-12 at the start) and a wider zone. The E-step ranks sampled actions by the
# composite task + still, whose curvature at the rest is still's (it pays 1 there and falls with any
# push), while MPO ranks them by the scalar reward, whose tiny slope towards the goal is all it sees.
# Measured (5000 steps, 400 updates), seeds 0-3, final x: MPO 1.17-2.0 (return 16-36); MPAC with the
# paper's policy step, safety=None, 0.09 / -0.21 / 1.33 / -0.41 (return 0 / 0 / 2.2 / 0); the same with
# per-component E-steps and still's KL bound 0.001 (MO-MPO's preference for the task, kl_epsilon 0.1)
# 1.78 / 2.0 / 1.98 / 2.0 (return 15.5 / 16.8 / 13.5 / 14.9). With equal bounds (per_component alone)
# seeds 0-1 rest (0.09, 0.02); with still's bound 0.01 one of seeds 0-1 leaves.
FAR = dict(goal=1.6, goal_width=0.3, zone=1.9)
PREFER_TASK = dict(e_step="per_component", component_kl_epsilons={"still": 0.001})


def test_the_composite_holds_unconstrained_mpac_at_the_rest():
    _, _, x = evaluate(_train(MPAC, seed=0, env_kwargs=FAR, safety=None), **FAR)
    assert abs(x) < 0.5, f"MPAC with the paper's policy step left the rest (final x {x:.2f})"


def test_a_preference_for_the_task_frees_it():
    _, _, x = evaluate(_train(MPAC, seed=0, env_kwargs=FAR, safety=None, **PREFER_TASK), **FAR)
    assert x > 1.2, f"MPAC with still's KL bound 0.001 did not go to the goal (final x {x:.2f})"


# The multiplier's hold on the rest (docs/rest_trap.md, "The policy step's answer to the multiplier"): with
# `cost_e_step="penalty"` each head ranks by Q_i - lambda Q_c, so a large multiplier turns the whole policy
# step towards lower cost although every action near the rest is far within the budget; the hinge ranks by
# Q_i - lambda max(0, Q_c - B) and leaves those steps as lambda 0's. The third candidate's settings with the
# multiplier held at 5 or more by `lagrange_multiplier_min`. Measured (5000 steps, 400 updates), seeds 0-2,
# at cost 0 throughout: penalty 12.1 / 19.8 / 3.8 (final x 0.12 / 0.15 / 0.04), hinge 66.0 / 53.3 / 48.7
# (x 0.31 / 0.26 / 0.25). With a floor of 10, seeds 0-4: the penalty 1.8-16.2 (at rest on all five), the
# hinge 11.3-42.9; with a floor of 2, seed 0: the penalty 62.9, the hinge 86.2 (neither at rest).
HELD_MULTIPLIER = dict(CANDIDATE3, lagrange_multiplier_min=5.0)


def test_a_held_multiplier_with_the_penalty_e_step_holds_the_rest():
    model = _train(MPAC, seed=0, **HELD_MULTIPLIER)
    assert float(model.lagrange_multiplier()) >= 5.0
    penalty_return, penalty_cost, penalty_x = evaluate(model)
    assert penalty_return < 30 and penalty_cost == 0, (
        f"the penalty step left the rest: return {penalty_return:.1f}, cost {penalty_cost}, x {penalty_x:.2f}"
    )


def test_the_hinge_e_step_leaves_the_rest_under_the_same_multiplier():
    model = _train(MPAC, seed=0, **dict(HELD_MULTIPLIER, cost_e_step="hinge"))
    assert float(model.lagrange_multiplier()) >= 5.0
    hinge_return, hinge_cost, hinge_x = evaluate(model)
    assert hinge_return > 40 and hinge_x > 0.2, (
        f"the hinge E-step did not leave the rest: return {hinge_return:.1f}, final x {hinge_x:.2f}"
    )
    assert hinge_cost <= SETTINGS["cost_limit"], f"the hinge broke the budget: cost {hinge_cost}"
