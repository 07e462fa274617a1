"""MPAC end to end on the toy env: it trains, logs, is deterministic, and rejects bad input."""

import copy

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch as th
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import polyak_update
from toolchain import needs_cpu_toolchain

from sb3_mpac.common.arguments import HyperparameterError
from sb3_mpac.common.safety import PID_MULTIPLIER, multiplier_value
from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC
from sb3_mpac.mpac.policies import MIN_STD

TINY = dict(
    learning_starts=50,
    train_freq=25,
    batch_size=32,
    buffer_size=2_000,
    n_action_samples=4,
    n_perturbations=3,
    policy_kwargs=dict(net_arch=[16, 16]),
)


def tiny(env=None, **kwargs):
    return MPAC("MlpPolicy", env if env is not None else SafePointMassEnv(), **{**TINY, "seed": 0, **kwargs})


def params(model):
    return th.cat([p.detach().flatten() for p in model.policy.state_dict().values()])


def test_learns_and_logs_every_quantity(tmp_path):
    model = tiny()
    assert model.component_risks == ["cvar_0.5", "expectation"]  # the env's reward_risks
    assert model.critic.n_heads == 3 and model.critic.n_critics == 2
    model.set_logger(configure(str(tmp_path), ["csv"]))
    before = params(model)
    model.learn(300, log_interval=1)
    after = params(model)
    assert th.all(th.isfinite(after)) and not th.allclose(before, after)
    assert model._n_updates == 250
    log = pd.read_csv(tmp_path / "progress.csv")
    expected = [
        "rollout/ep_rew_mean",
        "rollout/ep_cost_mean",
        "train/critic_loss",
        "train/critic_loss_goal",
        "train/critic_loss_effort",
        "train/critic_loss_cost",
        "train/actor_loss",
        "train/temperature",
        "train/temperature_penalty",
        "train/dual_kl_mean",
        "train/dual_kl_std",
        "train/kl_mean",
        "train/kl_std",
        "train/policy_std",
        "train/cost_estimate",
        "train/cost_budget",
        "train/cost_mode_fraction",
        "train/phi_goal",
        "train/phi_effort",
        "train/n_updates",
    ]
    missing = [key for key in expected if key not in log.columns]
    assert not missing
    last = log.dropna(subset=["train/critic_loss"]).iloc[-1]
    assert last["train/phi_goal"] + last["train/phi_effort"] == pytest.approx(1.0, abs=1e-5)
    assert last["train/critic_loss"] == pytest.approx(
        sum(last[f"train/critic_loss_{name}"] for name in ("goal", "effort", "cost")), rel=1e-4
    )
    assert last["train/temperature"] > 0 and last["train/cost_budget"] == pytest.approx(10.0)
    # The policy's std on a batch: the actor's own output (softplus floor MIN_STD, start near INIT_STD)
    obs = th.as_tensor(model.replay_buffer.observations[:256, 0], dtype=th.float32)
    with th.no_grad():
        std_now = model.actor(model.policy.obs_features(obs))[1].mean().item()
    assert MIN_STD < last["train/policy_std"] < 1.0
    assert last["train/policy_std"] == pytest.approx(std_now, rel=0.2)


def test_episode_cost_is_the_sum_of_info_costs():
    model = tiny(SafePointMassEnv(max_episode_steps=20, hazard_radius=10.0))  # always in the hazard
    model.learn(60)
    assert list(model.ep_cost_buffer) == [20.0, 20.0, 20.0]


def test_same_seed_same_parameters():
    # Seeding happens at construction (SB3), so each model is built right before it learns
    runs = {}
    for name, seed in (("first", 3), ("second", 3), ("other", 4)):
        runs[name] = params(tiny(seed=seed).learn(150))
    assert th.equal(runs["first"], runs["second"])
    assert not th.equal(runs["first"], runs["other"])


@pytest.mark.parametrize("safety", ["crpo", "lagrangian"])
def test_safety_reacts_to_a_violated_budget(safety):
    # Cost 1 at every step and a zero budget: the constraint is violated throughout
    env = SafePointMassEnv(max_episode_steps=50, hazard_radius=10.0)
    model = tiny(env, safety=safety, cost_limit=0.0, tau=0.2)
    model.learn(250)
    model.train(gradient_steps=10, batch_size=32)
    logged = model.logger.name_to_value
    if safety == "crpo":
        assert logged["train/cost_mode_fraction"] == 1.0
        relaxed = tiny(SafePointMassEnv(max_episode_steps=50, hazard_radius=10.0), cost_limit=1000.0, tau=0.2)
        relaxed.learn(250)
        relaxed.train(gradient_steps=10, batch_size=32)
        assert relaxed.logger.name_to_value["train/cost_mode_fraction"] == 0.0
    else:
        assert logged["train/lagrange_multiplier"] > np.log(2.0)  # softplus(0): it only rose


def test_fixed_weights_and_scalar_reward():
    model = tiny(weighting="fixed", fixed_weights=[3.0, 1.0])
    model.learn(100)
    phi = model._component_weights(th.zeros(5, 4))
    assert th.allclose(phi, th.tensor([[0.75] * 5, [0.25] * 5]))
    scalar = tiny(use_vector_reward=False)
    assert scalar.component_risks == ["expectation"] and scalar.critic.n_heads == 2
    scalar.learn(100)
    buffer = scalar.replay_buffer
    np.testing.assert_array_equal(buffer.vector_rewards[:100, 0, 0], buffer.rewards[:100, 0])


def test_fixed_weights_by_component_name():
    # by name, as component_kl_epsilons: the others get 1, or the "*" entry
    phi = tiny(weighting="fixed", fixed_weights={"goal": 3.0})._fixed_phi
    th.testing.assert_close(phi, th.tensor([0.75, 0.25]))
    phi = tiny(weighting="fixed", fixed_weights={"effort": 1.0, "*": 0.0})._fixed_phi
    th.testing.assert_close(phi, th.tensor([0.0, 1.0]))
    with pytest.raises(
        ValueError, match=r"names \['task'\], which are not reward components; valid: \['goal', 'effort'\]"
    ):
        tiny(weighting="fixed", fixed_weights={"task": 1.0})
    with pytest.raises(ValueError, match=r"fixed_weights\['goal'\] must be a finite number >= 0, got -1"):
        tiny(weighting="fixed", fixed_weights={"goal": -1.0})
    with pytest.raises(ValueError, match="Fixed weights"):  # all zero: no weight to normalize
        tiny(weighting="fixed", fixed_weights={"*": 0.0})


def test_reward_risks_forms():
    assert tiny(reward_risks="wang_0.75").component_risks == ["wang_0.75", "wang_0.75"]
    assert tiny(reward_risks=["cvar_0.2", "power_0.5"]).component_risks == ["cvar_0.2", "power_0.5"]


def test_env_without_cost_warns_once_and_trains():
    with pytest.warns(UserWarning, match="constraint is inactive") as record:
        model = MPAC("MlpPolicy", "Pendulum-v1", **{**TINY, "seed": 0})
        model.learn(120)
    assert sum("inactive" in str(w.message) for w in record) == 1
    assert model.component_names == ["reward"]
    # The warnings point at the caller, not into SB3; the missing vector reward is named too
    assert {w.filename for w in record} == {__file__}
    assert sum("no info['vector_reward']" in str(w.message) for w in record) == 1


def test_warnings_only_where_they_apply():
    import warnings

    from sb3_mpac import MPO

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        MPO("MlpPolicy", "Pendulum-v1", **{**TINY, "seed": 0}).learn(60)  # unconstrained, scalar reward
        tiny().learn(60)  # the toy env has both
    assert not [w for w in record if "info[" in str(w.message)]


class NaNReward(gym.Wrapper):
    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float("nan"), terminated, truncated, info


class NoRisksVectorReward(gym.Wrapper):
    """Gives 2-component vector rewards without exposing reward_risks / reward_names."""

    def __getattr__(self, name):
        if name in ("reward_risks", "reward_names"):
            raise AttributeError(name)
        return super().__getattr__(name)

    def get_wrapper_attr(self, name):
        if name in ("reward_risks", "reward_names"):
            raise AttributeError(name)
        return super().get_wrapper_attr(name)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(reward_risks=["cvar_0.5", "cvar_0.3", "cvar_0.1"]), "3 entries .* 2 reward components"),
        (dict(reward_risks="cvar_2"), "cvar_2"),
        (dict(reward_risks="gaussian_1"), "gaussian_1"),
        (dict(cost_risk="wang_x"), "wang_x"),
        (dict(cost_limit=-1.0), "cost_limit"),
        (dict(safety="ppo"), "safety"),
        (dict(weighting="learned"), "weighting"),
        (dict(weighting="fixed", fixed_weights=[1.0]), "Fixed weights"),
        (dict(weighting="fixed", fixed_weights=[-1.0, 2.0]), "Fixed weights"),
        (dict(n_perturbations=0), "n_perturbations"),
        (dict(use_vector_reward=False, reward_risks=["cvar_0.5", "cvar_0.3"]), "2 entries"),
        (dict(max_grad_norm=0.0), "max_grad_norm"),
        (dict(critic_max_grad_norm=-1.0), "critic_max_grad_norm"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tiny(**kwargs)


def test_non_box_action_space():
    with pytest.raises(ValueError, match="Box"):
        MPAC("MlpPolicy", "CartPole-v1")


def test_nan_reward_and_vector_length_mismatch_raise_during_learn():
    with pytest.raises(ValueError, match="Non-finite reward"):
        tiny(NaNReward(SafePointMassEnv())).learn(10)
    model = tiny(NoRisksVectorReward(SafePointMassEnv()), reward_risks=["cvar_0.5", "cvar_0.3", "cvar_0.1"])
    with pytest.raises(ValueError, match="length 2 but 3 risk measures"):
        model.learn(10)


def test_update_is_a_function_of_its_sample_and_noise():
    # Same sample and same pre-drawn noise from two different RNG states: the same update
    # SGD: a first Adam step is about lr * sign(grad), which would hide the noise's effect below
    sgd = dict(learning_starts=100, policy_kwargs=dict(net_arch=[16, 16], optimizer_class=th.optim.SGD))
    a, b = tiny(**sgd), tiny(**sgd)
    a.learn(60)  # fills a's buffer, no update yet: a and b still have the same parameters
    th.testing.assert_close(params(a), params(b))
    data = a.replay_buffer.sample(32)
    noise = a._draw_noise(32)
    assert noise.perturbation.shape == (3, 32, 4) and noise.e_step.shape == (4, 32, 2)
    assert noise.target_action.shape == (1, 32, 2)  # shared by the 3 perturbed copies
    th.manual_seed(1)
    stats_a = a._update(data, noise)
    th.manual_seed(2)
    stats_b = b._update(data, noise)
    th.testing.assert_close(stats_a, stats_b)
    th.testing.assert_close(params(a), params(b))
    # ... and the noise is used: other noise, another update
    c = tiny(**sgd)
    th.manual_seed(123)  # (constructing a model with seed 0 re-seeds the global RNG)
    c._update(data, c._draw_noise(32))
    assert not th.equal(params(c), params(a))
    # Without perturbations the target actor needs one noise row per transition
    plain = tiny(robust=False)._draw_noise(32)
    assert plain.perturbation.shape == (0, 32, 4) and plain.target_action.shape == (1, 32, 2)


def test_cuda_graph_needs_cuda_and_a_constant_learning_rate(tmp_path):
    if th.cuda.is_available():
        with pytest.raises(ValueError, match="constant learning_rate"):
            tiny(cuda_graph=True, device="cuda", learning_rate=lambda progress: 1e-3 * progress)
    with pytest.raises(ValueError, match="cuda_graph=True needs a CUDA device, got device cpu"):
        tiny(cuda_graph=True, device="cpu")
    with pytest.raises(TypeError, match="cuda_graph must be True or False"):
        tiny(cuda_graph="yes")
    # Off: the optimizers are not capturable, also after loading parameters saved capturable (as a
    # cuda_graph run saves them): on the CPU a capturable Adam would refuse to step
    model = tiny(device="cpu")
    groups = [g for opt in model._optimizers() for g in opt.param_groups]
    assert not any(g["capturable"] for g in groups)
    for group in groups:
        group["capturable"] = True
    model.save(tmp_path / "capturable")
    loaded = MPAC.load(tmp_path / "capturable", env=SafePointMassEnv(), device="cpu")
    assert not any(g["capturable"] for opt in loaded._optimizers() for g in opt.param_groups)
    loaded.set_logger(configure(None, []))
    loaded.learn(80)  # trains (learning_starts 50)
    assert loaded._n_updates > 0


@needs_cpu_toolchain
def test_eager_pytorch_is_the_default_and_fused_cpu_kernels_an_option(monkeypatch):
    model = tiny(device="cpu")
    assert not model.critic_target.fused_kernels and not model.critic.fused_kernels
    assert not model.actor.fused_kernels
    # Asked for explicitly without a compiler: an error that names the way out
    import torch.utils.cpp_extension as cpp_extension

    from sb3_mpac.common import cpu_kernels

    def no_compiler(*args, **kwargs):
        raise RuntimeError("Ninja is required to load C++ extensions")

    monkeypatch.setattr(cpu_kernels, "_module", None)
    monkeypatch.setattr(cpp_extension, "load_inline", no_compiler)
    with pytest.raises(RuntimeError, match="fused_kernels=True needs a C\\+\\+ compiler"):
        tiny(device="cpu", policy_kwargs=dict(net_arch=[16, 16], fused_kernels=True))


@needs_cpu_toolchain
def test_fused_cpu_kernels_when_asked_for():
    fused = tiny(device="cpu", policy_kwargs=dict(net_arch=[16, 16], fused_kernels=True))
    assert fused.critic_target.fused_kernels and fused.critic.fused_kernels and fused.actor.fused_kernels
    fused.set_logger(configure(None, []))
    fused.learn(80)


def test_target_update_is_sb3_polyak_update():
    model = tiny(tau=0.3)
    for module in (model.critic, model.actor):  # online networks moved away from their targets
        for param in module.parameters():
            param.data.add_(th.randn_like(param))
    expected = copy.deepcopy(model.policy)
    before = [param.clone() for param in model.critic_target.parameters()]
    polyak_update(expected.critic.parameters(), expected.critic_target.parameters(), 0.3)
    polyak_update(expected.actor.parameters(), expected.actor_target.parameters(), 0.3)
    model._polyak_update()
    for key, value in expected.state_dict().items():
        assert th.equal(model.policy.state_dict()[key], value), key
    after = model.critic_target.parameters()
    assert all(not th.equal(param, old) for param, old in zip(after, before, strict=True))  # they moved


def test_long_update_blocks_show_progress_and_count_every_update(capsys, monkeypatch):
    model = tiny(verbose=1, train_freq=(1, "episode"), gradient_steps=40)
    monkeypatch.setattr(MPAC, "progress_interval_s", 0.0)
    model.set_logger(configure(None, []))
    model.learn(100)  # one episode of 100 steps, past learning_starts: one block of 40 updates
    lines = [line for line in capsys.readouterr().out.splitlines() if "of this block" in line]
    assert lines and lines[0].startswith("update 1/40 of this block")
    assert model._n_updates == 40
    # Interrupted mid-block (Ctrl-C): the finished updates are counted, the model stays usable
    calls = {"n": 0}
    update = model._update

    def interrupted(*args):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return update(*args)

    monkeypatch.setattr(model, "_update", interrupted)
    with pytest.raises(KeyboardInterrupt):
        model.learn(100, reset_num_timesteps=False)
    assert model._n_updates == 43
    assert model.predict(np.zeros(4, np.float32), deterministic=True)[0].shape == (2,)


def test_periodic_target_copies():
    # Acme's schedule: tau = 1 every 3 updates for the critics; the actor target copied every 2
    model = tiny(tau=1.0, target_update_interval=3, actor_target_update_interval=2)
    model.set_logger(configure(None, []))
    model.learn(60)  # fills the buffer

    def same(online, target) -> bool:
        return all(th.equal(a, b) for a, b in zip(online.parameters(), target.parameters(), strict=True))

    start = model._n_updates
    for step in range(1, 7):
        model.train(1, 32)
        count = start + step
        assert same(model.critic, model.critic_target) == (count % 3 == 0), count
        assert same(model.actor, model.actor_target) == (count % 2 == 0), count


@pytest.mark.parametrize("actor_norm, critic_norm", [(0.5, None), (None, 2.0), (None, None)])
def test_gradient_clipping_of_actor_and_critic(monkeypatch, actor_norm, critic_norm):
    # max_grad_norm clips the actor's gradient only (the RAMU reference's policy-gradient clip);
    # critic_max_grad_norm the critics'
    model = tiny(max_grad_norm=actor_norm, critic_max_grad_norm=critic_norm)
    model.learn(60)
    clipped = []
    clip = th.nn.utils.clip_grad_norm_

    def spy(parameters, max_norm, **kwargs):
        parameters = list(parameters)
        clipped.append((max_norm, {id(p) for p in parameters}))
        return clip(parameters, max_norm, **kwargs)

    monkeypatch.setattr(th.nn.utils, "clip_grad_norm_", spy)
    model.train(2, 32)
    actor = {id(p) for p in model.actor.parameters()}
    critic = {id(p) for p in model.critic.parameters()}
    expected = [(norm, group) for norm, group in ((critic_norm, critic), (actor_norm, actor)) if norm]
    assert clipped == expected * 2  # per update: the critic step, then the M-step


def test_component_influence_is_what_the_policy_step_uses():
    model = tiny()
    model.learn(150)
    env = SafePointMassEnv()
    states = np.stack([env.reset(seed=k)[0] for k in range(7)])
    parts = model.component_influence(states)
    assert set(parts) == {"phi", "grad_norm", "q"} and all(v.shape == (7, 2) for v in parts.values())
    obs = th.as_tensor(states)
    # the weights of the update (Eq. 9-10), one inner step from uniform: softmax(grad_norm / m / tau)
    expected = th.softmax(th.as_tensor(parts["grad_norm"]) / 2 / model.influence_tau, dim=1)
    np.testing.assert_allclose(parts["phi"], expected.numpy(), rtol=1e-5)
    # the gradient norms and values of the reward heads (twin minimum) at the policy's mean action
    q, norms = reward_heads_at_the_mean(model, obs, 3)
    np.testing.assert_allclose(parts["q"], q, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(parts["grad_norm"], norms, rtol=1e-4, atol=1e-7)
    # one observation, as for predict
    single = model.component_influence(states[0])
    np.testing.assert_allclose(single["phi"], parts["phi"][:1], rtol=1e-6)


def reward_heads_at_the_mean(model, obs, n_heads):
    """Q and ||grad_a Q|| of each reward head (twin minimum), straight from the critic: (B, m) each."""
    action = model.actor(obs)[0].detach().clamp(-1, 1).requires_grad_(True)
    q = model.critic(obs, action).view(n_heads, 2, -1).amin(dim=1)[:-1]  # members head-major; cost last
    grads = [th.autograd.grad(q[i].sum(), action, retain_graph=True)[0] for i in range(n_heads - 1)]
    norms = th.stack([th.linalg.vector_norm(g, dim=1) for g in grads], dim=1)
    return q.detach().T.numpy(), norms.numpy()


def test_component_influence_of_fixed_weights_and_a_scalar_reward():
    fixed_model = tiny(weighting="fixed", fixed_weights=[3.0, 1.0])
    states = np.stack([SafePointMassEnv().reset(seed=k)[0] for k in range(3)])
    fixed = fixed_model.component_influence(states)
    np.testing.assert_allclose(fixed["phi"], [[0.75, 0.25]] * 3)
    q, norms = reward_heads_at_the_mean(fixed_model, th.as_tensor(states), 3)
    np.testing.assert_allclose(fixed["q"], q, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(fixed["grad_norm"], norms, rtol=1e-4, atol=1e-7)
    fixed["phi"][:] = 0.0  # a new array: the model's weights stay
    np.testing.assert_allclose(fixed_model.component_influence(states[0])["phi"], [[0.75, 0.25]])
    pendulum = tiny(env=gym.make("Pendulum-v1"))
    obs = np.random.default_rng(0).normal(size=(4, 3)).astype(np.float32)
    scalar = pendulum.component_influence(obs)
    assert scalar["phi"].shape == (4, 1) and np.all(scalar["phi"] == 1.0)
    q, norms = reward_heads_at_the_mean(pendulum, th.as_tensor(obs), 2)
    np.testing.assert_allclose(scalar["q"], q, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(scalar["grad_norm"], norms, rtol=1e-4, atol=1e-7)


def test_component_influence_under_no_grad_and_of_non_flat_observations():
    model = tiny()
    states = np.stack([SafePointMassEnv().reset(seed=k)[0] for k in range(3)])
    plain = model.component_influence(states)
    for context in (th.no_grad, th.inference_mode):
        with context():
            again = model.component_influence(states)
        for key in plain:
            np.testing.assert_array_equal(again[key], plain[key])
    assert all(p.grad is None for p in model.policy.parameters())
    # a (2, 2) Box: the policy's features extractor flattens it, here as in the update
    env = gym.wrappers.ReshapeObservation(SafePointMassEnv(), (2, 2))
    square = tiny(env=env)
    parts = square.component_influence(states.reshape(3, 2, 2))
    assert parts["phi"].shape == (3, 2)
    np.testing.assert_allclose(parts["phi"].sum(axis=1), 1.0, rtol=1e-6)


def test_pid_lagrangian_follows_the_violation_and_survives_save_load(tmp_path):
    from sb3_mpac.common.safety import PID_INTEGRAL, PID_MULTIPLIER

    # Cost 1 at every step and a zero budget: violated throughout, so the integral only rises
    env = SafePointMassEnv(max_episode_steps=50, hazard_radius=10.0)
    model = tiny(env, safety="lagrangian", cost_limit=0.0, tau=0.2, lagrangian_pid=[0.5, 0.01, 0.0])
    raw_before = model.raw_lagrange_multiplier.detach().clone()
    model.learn(250)
    model.train(gradient_steps=10, batch_size=32)
    state = model.pid_state.clone()
    estimate = float(state[1])
    assert estimate > 0 and float(state[PID_INTEGRAL]) > 0
    # lambda = K_P x violation + integral (no derivative gain), the value the policy step logs
    expected = 0.5 * estimate + float(state[PID_INTEGRAL])
    assert float(state[PID_MULTIPLIER]) == pytest.approx(expected, rel=1e-5)
    assert model.logger.name_to_value["train/lagrange_multiplier"] > 0
    assert th.equal(model.raw_lagrange_multiplier, raw_before)  # Adam's multiplier is not used
    assert th.equal(model.lagrange_multiplier(), state[PID_MULTIPLIER])
    # one update logs the multiplier its policy step used, the one from before the update (the
    # state changes in the update: the integral rises while the constraint is violated)
    used = float(model.lagrange_multiplier())
    model.train(gradient_steps=1, batch_size=32)
    assert float(model.pid_state[PID_MULTIPLIER]) > used
    assert model.logger.name_to_value["train/lagrange_multiplier"] == pytest.approx(used, rel=1e-6)
    model.save(tmp_path / "pid.zip")
    loaded = MPAC.load(tmp_path / "pid.zip", env=env)
    assert th.equal(loaded.pid_state, model.pid_state) and loaded.lagrangian_pid == [0.5, 0.01, 0.0]


def test_the_constraint_on_recent_episodes_is_their_mean_cost_on_the_budgets_scale(tmp_path):
    from sb3_mpac.common.arguments import HyperparameterError
    from sb3_mpac.common.safety import PID_INTEGRAL, PID_PREVIOUS, discounted_budget

    # Cost 1 at every step of 50-step episodes: each finished episode costs 50
    env = SafePointMassEnv(max_episode_steps=50, hazard_radius=10.0)
    episodes = dict(
        safety="lagrangian",
        constraint_states="episodes",
        constraint_episodes=3,
        cost_limit=20.0,
        cost_horizon=50,
    )
    model = tiny(env, **episodes, lagrangian_pid=[0.5, 0.01, 0.0])
    assert model.recent_episode_cost() == pytest.approx(model.cost_budget)  # no episode yet: no violation
    model.learn(250)
    assert list(model.ep_cost_buffer) == [50.0] * 5
    # what the last update compared with the budget: (50 / 50) / (1 - gamma), against (20 / 50) / (1 - gamma)
    expected = discounted_budget(50.0, 50, model.gamma)
    assert model.recent_episode_cost() == pytest.approx(expected)
    assert float(model.pid_state[PID_PREVIOUS]) == pytest.approx(expected, rel=1e-6)
    assert model.logger.name_to_value["train/cost_estimate"] == pytest.approx(expected, rel=1e-6)
    # the integral's violation clipped (lagrangian_pid_clip=1): the integral rises by K_I x 1 per update
    # (every update sees a finished episode: the first train() comes after the first episode's end)
    clipped = tiny(env, **episodes, lagrangian_pid=[0.0, 0.01, 0.0], lagrangian_pid_clip=1.0)
    clipped.learn(250)
    assert float(clipped.pid_state[PID_INTEGRAL]) == pytest.approx(0.01 * 1.0 * clipped._n_updates, rel=1e-4)
    # only the last constraint_episodes count, and the next train() feeds them to the update
    model.ep_cost_buffer.extend([0.0, 0.0, 30.0])
    assert model.recent_episode_cost() == pytest.approx(discounted_budget(10.0, 50, model.gamma))
    model.train(1, 32)
    assert float(model.pid_state[PID_PREVIOUS]) == pytest.approx(discounted_budget(10.0, 50, model.gamma))
    # the episodes are saved with the model: a loaded model's constraint goes on from them
    model.save(tmp_path / "episodes.zip")
    loaded = MPAC.load(tmp_path / "episodes.zip", env=env)
    assert list(loaded.ep_cost_buffer) == list(model.ep_cost_buffer)
    loaded.learn(1, reset_num_timesteps=False)  # (learn sets up the logger; its one step ends no episode)
    loaded.train(1, 32)
    assert float(loaded.pid_state[PID_PREVIOUS]) == pytest.approx(discounted_budget(10.0, 50, model.gamma))
    with pytest.raises(ValueError, match=r"constraint_episodes=200 is more than the 100 episodes kept"):
        tiny(safety="lagrangian", constraint_states="episodes", constraint_episodes=200)
    with pytest.raises(HyperparameterError, match="constraint_episodes"):
        tiny(safety="lagrangian", constraint_states="episodes", constraint_episodes=0)


def test_pid_lagrangian_bad_input_is_refused():
    from sb3_mpac.common.arguments import HyperparameterError

    with pytest.raises(HyperparameterError, match="three gains"):
        tiny(safety="lagrangian", lagrangian_pid=[0.1, 0.01])
    with pytest.raises(HyperparameterError, match="lagrangian_pid K_I"):
        tiny(safety="lagrangian", lagrangian_pid=[0.1, -0.01, 0.0])
    with pytest.raises(HyperparameterError, match="needs safety='lagrangian'"):
        tiny(safety="crpo", lagrangian_pid=[0.1, 0.01, 0.0])
    with pytest.raises(HyperparameterError, match=r"lagrangian_pid_clip=5.0 clips the PID integral: it"):
        tiny(safety="lagrangian", lagrangian_pid_clip=5.0)
    with pytest.raises(HyperparameterError, match="lagrangian_pid_clip"):
        tiny(safety="lagrangian", lagrangian_pid=[0.1, 0.01, 0.0], lagrangian_pid_clip=-1.0)


@pytest.mark.parametrize("pid", [None, [0.3, 1e-4, 0.0]])
def test_lagrange_multiplier_min_floors_the_multiplier_used_not_the_controller(pid):
    model = tiny(safety="lagrangian", lagrangian_pid=pid, lagrange_multiplier_min=2.5)
    model.learn(250)
    assert float(model.lagrange_multiplier()) >= 2.5
    assert model.logger.name_to_value["train/lagrange_multiplier"] >= 2.5
    free = tiny(safety="lagrangian", lagrangian_pid=pid)
    free.learn(250)
    # the same controller state without the floor: the floor changes the value used, not the controller
    controller = (
        free.pid_state[PID_MULTIPLIER] if pid else multiplier_value(free.raw_lagrange_multiplier).detach()
    )
    assert float(controller) < 2.5
    assert float(free.lagrange_multiplier()) == pytest.approx(float(controller))


def test_lagrange_multiplier_min_bad_input_is_refused():
    with pytest.raises(
        HyperparameterError, match=r"lagrange_multiplier_min must be a finite number >= 0, got -1"
    ):
        tiny(safety="lagrangian", lagrange_multiplier_min=-1.0)
    with pytest.raises(HyperparameterError, match="lagrange_multiplier_min must be a finite number"):
        tiny(safety="lagrangian", lagrange_multiplier_min=float("nan"))
    with pytest.raises(HyperparameterError, match="needs safety='lagrangian', got safety='crpo'"):
        tiny(safety="crpo", lagrange_multiplier_min=1.0)


@pytest.mark.parametrize("cost_e_step", ["mixture", "penalty", "hinge"])
def test_per_component_temperatures_are_logged_and_the_unused_cost_e_step_is_not_solved(cost_e_step):
    model = tiny(safety="lagrangian", e_step="per_component", cost_e_step=cost_e_step, init_temperature=3.0)
    model.learn(250)
    logged = model.logger.name_to_value
    names = [*model.component_names, "cost"]
    per_head = [logged[f"train/temperature_{name}"] for name in names]
    assert all(value > 0 for value in per_head)
    # The reward heads' temperatures are solved in both modes
    assert all(value != pytest.approx(3.0) for value in per_head[:-1])
    assert ("train/cost_over_budget_fraction" in logged) == (cost_e_step == "hinge")
    if cost_e_step == "hinge":
        assert 0.0 <= logged["train/cost_over_budget_fraction"] <= 1.0
    if cost_e_step in ("penalty", "hinge"):
        # The reward heads rank by Q_i - lambda Q_c (or its hinge): the cost's own E-step is neither
        # solved nor in the mean
        assert float(model.temperature[-1]) == 3.0
        assert logged["train/temperature"] == pytest.approx(np.mean(per_head[:-1]), rel=1e-4)
    else:
        assert float(model.temperature[-1]) != 3.0
        assert logged["train/temperature"] == pytest.approx(np.mean(per_head), rel=1e-4)


def test_composite_e_step_logs_no_per_component_temperatures():
    model = tiny()
    model.learn(150)
    assert not [
        key
        for key in model.logger.name_to_value
        if key.startswith("train/temperature_") and key != "train/temperature_penalty"
    ]
