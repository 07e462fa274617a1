"""TD targets: the risk is over the perturbed models of E_{a'~pi}[Q(s', a')], not over action noise;
critic inputs clipped to the action box; the divergence guard stops training on garbage."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure

from sb3_mpac import MPO, DivergenceError
from sb3_mpac.common.guard import divergence_verdict, target_bounds
from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC

TINY = dict(
    learning_starts=50,
    train_freq=25,
    batch_size=64,
    buffer_size=2_000,
    n_action_samples=4,
    policy_kwargs=dict(net_arch=[16, 16], fused_kernels=False),
    seed=0,
)


def noisy_model(**kwargs) -> MPAC:
    """A filled buffer and critics/actor whose outputs vary across actions (randomized parameters)."""
    # (q_bound_tolerance=None: random critics give targets the divergence guard would stop)
    model = MPAC("MlpPolicy", SafePointMassEnv(), **{**TINY, "q_bound_tolerance": None, **kwargs})
    model.learn(60)
    generator = th.Generator().manual_seed(0)
    with th.no_grad():
        for net in (model.critic_target, model.actor_target):
            for p in net.parameters():
                p.copy_(th.randn(p.shape, generator=generator) * 0.7)
        model.critic_target.output_scale.fill_(1.0)  # (normalize_values set them from the returns)
    return model


def targets_of(model: MPAC, batch: int = 64, seed: int = 0) -> th.Tensor:
    """The TD targets ``(H, B)`` of one sample; the same ``seed``, the same sample and noise."""
    np.random.seed(seed)  # noqa: NPY002 (the replay buffer samples with SB3's global numpy RNG)
    th.manual_seed(seed)
    data = model.replay_buffer.sample(batch)
    obs = model.policy.obs_features(data.observations)
    next_obs = model.policy.obs_features(data.next_observations)
    with th.no_grad():
        return model._td_targets(obs, data, next_obs, model._draw_noise(batch))


@pytest.mark.parametrize("risk", ["cvar_0.1", "wang_0.75", "cvar_0.5"])
def test_without_perturbations_every_risk_measure_is_the_expectation(risk):
    # epsilon = 0: the n perturbed next states are the real one, so the risk measure over the models
    # must give the expectation target. By default the n copies share their action noise: exact.
    for k in (1, 3):
        kwargs = dict(perturbation_epsilon=0.0, n_perturbations=5, target_action_samples=k)
        risky = noisy_model(reward_risks=risk, cost_risk=risk, **kwargs)
        plain = noisy_model(reward_risks="expectation", cost_risk="expectation", **kwargs)
        a, b = targets_of(risky, seed=7), targets_of(plain, seed=7)
        th.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)


def test_risk_measures_still_differ_with_perturbations():
    kwargs = dict(perturbation_epsilon=0.5, n_perturbations=5)
    risky = noisy_model(reward_risks="cvar_0.1", cost_risk="cvar_0.1", **kwargs)
    plain = noisy_model(reward_risks="expectation", cost_risk="expectation", **kwargs)
    a, b = targets_of(risky, seed=7), targets_of(plain, seed=7)
    assert th.all(a[:-1] <= b[:-1] + 1e-5) and th.all(a[-1] >= b[-1] - 1e-5)  # worse for reward and cost
    assert float((b - a).abs().mean()) > 1e-3


def test_independent_action_noise_bias_shrinks_with_more_action_samples():
    # Independent noise per copy: the risk measure also sees the a'-noise. With one action sample (the
    # old behaviour) cvar_0.1 on the cost takes the max over action noise, a clear positive bias; the
    # average over K samples before the risk measure shrinks it towards the Monte-Carlo error.
    def bias(k: int) -> float:
        kwargs = dict(perturbation_epsilon=0.0, n_perturbations=5, target_action_samples=k)
        kwargs.update(shared_target_noise=False)
        risky = noisy_model(cost_risk="cvar_0.1", **kwargs)
        plain = noisy_model(cost_risk="expectation", **kwargs)
        a, b = targets_of(risky, 256, seed=3)[-1], targets_of(plain, 256, seed=3)[-1]
        return float((a - b).mean())

    one, many = bias(1), bias(32)
    assert one > 0.05  # the max of 5 noisy samples is above their mean
    assert 0 <= many < 0.3 * one


def test_critic_actions_are_clipped_to_the_box():
    model = noisy_model(clip_critic_actions=True, robust=False)
    seen = []
    heads = model.critic_target.heads

    def recording(obs, actions):
        seen.append(actions.detach().clone())
        return heads(obs, actions)

    model.critic_target.heads = recording
    with th.no_grad():  # target actor with a large std: unclipped samples would leave [-1, 1]
        model.actor_target.head.bias[model.actor.action_dim :] = 5.0
    model.train(1, 32)
    assert seen and all(a.abs().max() <= 1.0 for a in seen)
    unclipped = noisy_model(clip_critic_actions=False, robust=False)
    seen.clear()
    unclipped.critic_target.heads = recording
    with th.no_grad():
        unclipped.actor_target.head.bias[unclipped.actor.action_dim :] = 5.0
    unclipped.train(1, 32)
    assert any(a.abs().max() > 1.0 for a in seen)


def test_target_bounds_and_verdict():
    lows, highs = target_bounds([(0.0, 1.0), (-2.0, -1.0), None], gamma=0.9, tolerance=0.1)
    assert lows[:2] == pytest.approx([-1.0, -22.0]) and highs[:2] == pytest.approx([11.0, 2.0])
    assert lows[2] == -np.inf and highs[2] == np.inf
    assert target_bounds([(0.0, 1.0)], gamma=0.9, tolerance=None) == ([-np.inf], [np.inf])
    with pytest.raises(ValueError, match="q_bound_tolerance"):
        target_bounds([(0.0, 1.0)], 0.9, -1.0)
    with pytest.raises(ValueError, match="low <= high"):
        target_bounds([(1.0, 0.0)], 0.9, 0.1)
    bounds = th.tensor([[0.0, 0.0], [10.0, 10.0]])
    ok = th.tensor([[1.0, 0.5, 0.5, 2.0, 3.0]] * 3)  # 1 statistic, then minima (2) and maxima (2)
    assert divergence_verdict(ok, 1, bounds)[0] == -1
    bad = ok.clone()
    bad[2, 4] = 11.0  # the second head's maximum of the third update
    verdict = divergence_verdict(bad, 1, bounds)
    assert verdict[0] == 2 and verdict[5] == 11.0
    nan = ok.clone()
    nan[1, 0] = float("nan")
    assert divergence_verdict(nan, 1, bounds)[0] == 1


def set_cost_output(model: MPAC, value: float) -> None:
    """Make the target cost head output ``value`` everywhere (in its own units: divided by its scale)."""
    members = slice(-model.n_critics, None)
    with th.no_grad():
        model.critic_target.out.weight[members] = 0.0
        model.critic_target.out.bias[members] = value / model.critic_target.output_scale[members].view(
            -1, 1, 1
        )


def test_a_diverging_critic_stops_training_with_a_named_error(tmp_path):
    model = MPAC("MlpPolicy", SafePointMassEnv(), **TINY)
    model.learn(60)
    path = tmp_path / "model.zip"
    model.save(path)
    saved = path.read_bytes()
    set_cost_output(model, 1e4)  # far above 1 / (1 - gamma) = 100
    with pytest.raises(
        DivergenceError, match=r"update 26: a TD target of the 'cost' head is .*outside \[-100, 200\]"
    ):
        model.train(5, 32)
    assert model._n_updates == 25  # the updates before the bad one
    assert path.read_bytes() == saved  # what was saved stays
    # The range check can be switched off (only non-finite values stop then)
    lenient = MPAC("MlpPolicy", SafePointMassEnv(), **{**TINY, "q_bound_tolerance": None})
    lenient.learn(60)
    set_cost_output(lenient, 1e4)
    lenient.train(2, 32)
    set_cost_output(lenient, float("inf"))
    with pytest.raises(DivergenceError, match="train/critic_loss is (nan|inf)"):
        lenient.train(2, 32)


def test_q_means_are_logged_per_head(tmp_path):
    model = MPO("MlpPolicy", SafePointMassEnv(), **TINY)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(100)
    model.logger.dump(model.num_timesteps)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"train/q_reward_mean", "train/q_cost_mean"} <= set(header)


@pytest.mark.parametrize("clip", [True, False])
def test_td_targets_are_clipped_to_what_the_rewards_allow(clip):
    # A target cost head that says 150 everywhere: above 1 / (1 - gamma) = 100, inside the guard's
    # tolerance. The guard sees the raw targets; the loss uses them clipped to [0, 100] (clip) or raw.
    model = MPAC("MlpPolicy", SafePointMassEnv(), **{**TINY, "clip_td_targets": clip})
    model.learn(60)
    set_cost_output(model, 150.0)
    np.random.seed(3)  # noqa: NPY002 (SB3's replay buffer samples with the global numpy RNG)
    data = model.replay_buffer.sample(32)
    obs = model.policy.obs_features(data.observations)
    next_obs = model.policy.obs_features(data.next_observations)
    noise = model._draw_noise(32)
    with th.no_grad():
        raw = model._td_targets(obs, data, next_obs, noise)
        q = model.critic.heads(obs, data.actions)  # (H, n_critics, B), before the step
    low, high = (th.tensor(b).view(-1, 1) for b in target_bounds([(0.0, 1.0)] * 3, model.gamma, 0.0))
    assert raw[-1].min() > high[-1]  # every cost target overshoots
    expected = raw.clamp(low, high) if clip else raw
    scale = model.critic.output_scale.view(q.shape[0], q.shape[1], 1)
    expected_losses = 0.5 * ((q - expected.unsqueeze(1)) / scale).pow(2).mean(dim=2).sum(dim=1)
    losses, _, guard_range = model._critic_step(obs, data, next_obs, noise)
    th.testing.assert_close(losses, expected_losses)
    th.testing.assert_close(guard_range, th.cat([raw.amin(dim=1), raw.amax(dim=1)]))


def test_td_policy_draws_the_next_actions():
    # td_policy="online": the next actions come from the policy being trained (Eq. 29's pi(s')), not the
    # target actor; the same noise, so swapping the two actors' roles gives the same targets
    model = noisy_model()
    with th.no_grad():
        for p in model.actor.parameters():
            p.add_(th.randn_like(p))  # the online actor now differs from the target actor
    target_policy = targets_of(model, seed=5)
    model.td_policy = "online"
    online_policy = targets_of(model, seed=5)
    assert not th.allclose(target_policy, online_policy)
    model.actor_target.load_state_dict(model.actor.state_dict())
    model.td_policy = "target"
    th.testing.assert_close(targets_of(model, seed=5), online_policy)
    with pytest.raises(ValueError, match=r"td_policy must be one of \('target', 'online'\), got 'behaviour'"):
        MPAC("MlpPolicy", SafePointMassEnv(), **{**TINY, "td_policy": "behaviour"})


@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("k", [1, 3])
def test_cost_target_action_mean_is_the_deterministic_policys_target(k, shared):
    # cost_target_action="mean": the cost head's target takes the target policy's mean next action
    # (Q_c of the deterministic policy), the reward heads' targets stay those of the sampled actions
    model = noisy_model(target_action_samples=k, shared_target_noise=shared)
    sampled = targets_of(model, seed=4)
    model.cost_target_action = "mean"
    mean = targets_of(model, seed=4)
    th.testing.assert_close(mean[:-1], sampled[:-1])
    assert not th.allclose(mean[-1], sampled[-1])
    # ... which is the sampled target with the action noise switched off
    model.cost_target_action = "sampled"
    draw = model._draw_noise

    def without_action_noise(batch: int):
        noise = draw(batch)
        return noise._replace(target_action=th.zeros_like(noise.target_action))

    model._draw_noise = without_action_noise
    th.testing.assert_close(targets_of(model, seed=4)[-1], mean[-1])
    expected = r"cost_target_action must be one of \('sampled', 'mean'\), got 'mode'"
    with pytest.raises(ValueError, match=expected):
        MPAC("MlpPolicy", SafePointMassEnv(), **{**TINY, "cost_target_action": "mode"})


@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("cost_action", ["sampled", "mean"])
def test_cost_perturbation_epsilon_widens_the_cost_heads_set_only(shared, cost_action):
    # cost_perturbation_epsilon: the reward heads' targets are those of eps = 0.1, the cost head's those
    # of eps = 0.5, from the same draws (the same sample and noise for all three models)
    kwargs = dict(n_perturbations=5, target_action_samples=2, shared_target_noise=shared)
    kwargs.update(cost_target_action=cost_action)
    mixed = targets_of(noisy_model(perturbation_epsilon=0.1, cost_perturbation_epsilon=0.5, **kwargs), seed=7)
    narrow = targets_of(noisy_model(perturbation_epsilon=0.1, **kwargs), seed=7)
    wide = targets_of(noisy_model(perturbation_epsilon=0.5, **kwargs), seed=7)
    th.testing.assert_close(mixed[:-1], narrow[:-1], rtol=1e-5, atol=1e-5)
    th.testing.assert_close(mixed[-1], wide[-1], rtol=1e-5, atol=1e-5)
    assert float((wide[-1] - narrow[-1]).abs().mean()) > 1e-3  # (the two sets do differ)
    assert float((wide[:-1] - narrow[:-1]).abs().mean()) > 1e-3


def test_cost_perturbation_epsilon_is_checked():
    with pytest.raises(ValueError, match=r"cost_perturbation_epsilon must be a finite number >= 0.*-0.2"):
        MPAC("MlpPolicy", SafePointMassEnv(), cost_perturbation_epsilon=-0.2, **TINY)
    with pytest.raises(ValueError, match=r"shape \(\) or \(4,\)"):
        MPAC("MlpPolicy", SafePointMassEnv(), cost_perturbation_epsilon=th.full((3,), 0.2), **TINY)


def test_per_dimension_epsilon_counts_the_flattened_observation():
    # A (2, 2) observation Box: the perturbation acts on the 4 flattened coordinates, so a per-dimension
    # epsilon has 4 entries (set-up and the update agree), and one per row of the box is refused
    import gymnasium as gym

    class Square(gym.ObservationWrapper):
        def __init__(self, env: gym.Env):
            super().__init__(env)
            low, high = env.observation_space.low.reshape(2, 2), env.observation_space.high.reshape(2, 2)
            self.observation_space = gym.spaces.Box(low, high, dtype=env.observation_space.dtype)

        def observation(self, observation: np.ndarray) -> np.ndarray:
            return observation.reshape(2, 2)

    env = Square(SafePointMassEnv())
    model = MPAC("MlpPolicy", env, perturbation_epsilon=th.full((4,), 0.1), **TINY)
    model.learn(TINY["learning_starts"] + 2)
    assert model._n_updates > 0
    with pytest.raises(ValueError, match=r"shape \(\) or \(4,\).*got shape \(2,\)"):
        MPAC("MlpPolicy", env, perturbation_epsilon=th.full((2,), 0.1), **TINY)
