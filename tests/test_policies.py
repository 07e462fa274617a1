"""Policies: shapes, the batched critic ensemble equals a per-member reference, actor and predict."""

import pickle

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from toolchain import needs_cpu_toolchain
from torch.utils._python_dispatch import TorchDispatchMode

from sb3_mpac.mpac.policies import INIT_STD, MIN_STD, MPACPolicy

OBS = spaces.Box(-5, 5, (4,), np.float32)
ACT = spaces.Box(np.array([-2.0, 0.0], np.float32), np.array([2.0, 1.0], np.float32))


def make_policy(**kwargs):
    kwargs.setdefault("net_arch", [8, 8])
    return MPACPolicy(OBS, ACT, lambda _: 1e-3, n_heads=3, n_critics=2, **kwargs)


def reference_member(critic, e, obs, actions):
    """One member of the ensemble, computed the plain way: cat, Linear, LayerNorm, tanh, ELU."""
    weight = th.cat([critic.first_obs[e], critic.first_act[e]], dim=0)
    h = th.cat([obs, actions], dim=-1) @ weight + critic.first_bias[e, 0]
    h = F.layer_norm(h, h.shape[-1:]) * critic.first_norm.weight[e, 0] + critic.first_norm.bias[e, 0]
    h = th.tanh(h)
    for layer in critic.hidden:
        h = F.elu(h @ layer.weight[e] + layer.bias[e, 0])
    return (h @ critic.out.weight[e] + critic.out.bias[e, 0]).squeeze(-1)


def randomize(module):
    with th.no_grad():
        for param in module.parameters():
            param.normal_()


def test_ensemble_equals_per_member_reference():
    th.manual_seed(0)
    critic = make_policy().critic
    randomize(critic)  # so that the final small init does not hide differences
    obs, actions = th.randn(5, 4), th.randn(5, 2)
    q = critic(obs, actions)
    assert q.shape == (6, 5)
    for e in range(6):
        th.testing.assert_close(q[e], reference_member(critic, e, obs, actions))
    # Per-member inputs (E, B, .) give each member its own input
    obs_e, actions_e = th.randn(6, 5, 4), th.randn(6, 5, 2)
    q_e = critic(obs_e, actions_e)
    for e in range(6):
        th.testing.assert_close(q_e[e], reference_member(critic, e, obs_e[e], actions_e[e]))
    # K action rows per observation: row k * B + b pairs with observation b
    many = th.randn(3 * 5, 2)
    th.testing.assert_close(critic(obs, many), critic(obs.repeat(3, 1), many))
    # Only the first members
    th.testing.assert_close(critic(obs, actions, n_members=4), q[:4])
    assert critic.heads(obs, actions).shape == (3, 2, 5)


def test_per_member_actions_give_per_head_gradients_in_one_backward():
    th.manual_seed(1)
    critic = make_policy().critic
    randomize(critic)
    obs = th.randn(5, 4)
    actions = th.randn(6, 5, 2, requires_grad=True)
    (grad,) = th.autograd.grad(critic(obs, actions).sum(), actions)
    for e in range(6):
        a = actions[e].detach().requires_grad_()
        (expected,) = th.autograd.grad(reference_member(critic, e, obs, a).sum(), a)
        th.testing.assert_close(grad[e], expected)


def test_members_have_independent_parameters_and_targets_start_equal():
    policy = make_policy()
    w = policy.critic.first_obs
    assert not th.allclose(w[0], w[1]) and not th.allclose(w[0], w[2])
    for p, p_t in zip(policy.critic.parameters(), policy.critic_target.parameters(), strict=True):
        assert th.equal(p, p_t) and not p_t.requires_grad
    for p, p_t in zip(policy.actor.parameters(), policy.actor_target.parameters(), strict=True):
        assert th.equal(p, p_t) and not p_t.requires_grad


def test_actor_starts_near_init_std_and_predict_is_mean_mapped_to_box():
    th.manual_seed(2)
    policy = make_policy()
    obs = np.random.default_rng(0).normal(size=(7, 4)).astype(np.float32)
    mean, std = policy.actor(th.as_tensor(obs))
    assert mean.shape == std.shape == (7, 2)
    assert th.all((std > INIT_STD - 0.01) & (std < INIT_STD + MIN_STD + 0.01))
    action, _ = policy.predict(obs, deterministic=True)
    expected = ACT.low + 0.5 * (mean.detach().numpy() + 1) * (ACT.high - ACT.low)
    np.testing.assert_allclose(action, np.clip(expected, ACT.low, ACT.high), rtol=1e-5, atol=1e-6)
    # Stochastic actions are clipped to the Box
    with th.no_grad():
        policy.actor.head.bias[2:] = 10.0  # huge std
    sampled, _ = policy.predict(obs, deterministic=False)
    assert np.all(sampled >= ACT.low) and np.all(sampled <= ACT.high)
    assert np.any(sampled == ACT.low) or np.any(sampled == ACT.high)


def test_actor_sample_with_given_noise_is_mean_plus_std_noise():
    policy = make_policy()
    obs = th.randn(5, 4)
    mean, std = policy.actor(obs)
    noise = th.randn(3, 5, 2)
    th.testing.assert_close(policy.actor.sample(obs, 3, noise=noise), mean + std * noise)
    th.manual_seed(4)
    drawn = policy.actor.sample(obs)
    th.manual_seed(4)
    th.testing.assert_close(policy.actor.sample(obs, noise=th.randn(5, 2)), drawn)
    with pytest.raises(ValueError, match=r"noise must have shape \(3, 5, 2\), got \(5, 2\)"):
        policy.actor.sample(obs, 3, noise=th.randn(5, 2))


def test_net_arch_list_dict_and_default():
    assert make_policy(net_arch=None).critic.first_obs.shape == (6, 4, 256)
    policy = make_policy(net_arch=dict(pi=[5], qf=[7, 9]))
    assert policy.actor.head.in_features == 5
    assert len(policy.critic.hidden) == 1 and policy.critic.out.weight.shape == (6, 9, 1)


@pytest.mark.parametrize("net_arch", [[], [0, 3], dict(pi=[4]), dict(pi=[4], qf=[4], vf=[4]), "big"])
def test_bad_net_arch(net_arch):
    with pytest.raises(ValueError, match="net_arch"):
        make_policy(net_arch=net_arch)


def test_bad_spaces_and_heads():
    with pytest.raises(ValueError, match="Box"):
        MPACPolicy(OBS, spaces.Discrete(3), lambda _: 1e-3)
    with pytest.raises(ValueError, match="n_heads"):
        MPACPolicy(OBS, ACT, lambda _: 1e-3, n_heads=1)


def test_no_grad_path_reuses_scratch_without_corrupting_results():
    th.manual_seed(3)
    critic = make_policy(net_arch=[8, 6]).critic
    randomize(critic)
    critic.max_chunk_rows = 4  # chunked: several chunks per call share the scratch buffers
    obs, many = th.randn(4, 4), th.randn(3 * 4, 2)
    small_obs, small_actions = th.randn(2, 4), th.randn(2, 2)
    with th.no_grad():
        first = critic(obs, many)
        kept = first.clone()
        small = critic(small_obs, small_actions)  # different shapes, same buffers
        again = critic(obs, many)
    assert th.equal(first, kept)  # an earlier result is not overwritten by later calls
    th.testing.assert_close(again, first)
    with th.enable_grad():  # the autograd path allocates normally and agrees
        th.testing.assert_close(critic(obs, many), first)
        th.testing.assert_close(critic(small_obs, small_actions), small)
    assert critic._workspace  # buffers were kept ...
    copied = pickle.loads(pickle.dumps(critic))
    assert copied._workspace == {}  # ... but are not state
    with th.no_grad():
        th.testing.assert_close(copied(obs, many), first)


class CountMatmuls(TorchDispatchMode):
    def __init__(self) -> None:
        super().__init__()
        self.n = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
        self.n += func.__name__.split(".")[0] in ("bmm", "baddbmm")
        return func(*args, **(kwargs or {}))


def test_no_grad_calls_come_in_chunks_only_on_a_cpu():
    critic = make_policy().critic
    critic.max_chunk_rows = 4

    def n_matmuls(device: str) -> int:
        model = critic.to(device)
        with th.no_grad(), CountMatmuls() as counter:
            q = model(th.zeros(4, 4, device=device), th.zeros(3 * 4, 2, device=device))
        assert q.shape == (critic.n_members, 12)
        return counter.n

    # The observation block once, then per chunk: action block, hidden layer, output layer
    assert n_matmuls("cpu") == 1 + 3 * 3  # 3 chunks of 4 rows for the CPU caches
    assert n_matmuls("meta") == 1 + 3  # elsewhere (a GPU) one call: chunks would only add launches


def test_critic_refuses_actions_that_do_not_pair_with_the_observations():
    critic = make_policy().critic
    unpaired = "7 action rows cannot be paired with 4 observations"
    for grad in (True, False):  # the training path and the no-grad path
        with th.set_grad_enabled(grad), pytest.raises(ValueError, match=unpaired):
            critic(th.zeros(4, 4), th.zeros(7, 2))


def test_adam_is_fused_unless_configured():
    assert make_policy().critic.optimizer.defaults["fused"] is True
    policy = make_policy(optimizer_kwargs=dict(foreach=True))
    assert not policy.critic.optimizer.defaults["fused"]
    assert policy.optimizer_kwargs == dict(foreach=True)  # saved as given
    sgd = make_policy(optimizer_class=th.optim.SGD).actor.optimizer
    assert "fused" not in sgd.defaults or not sgd.defaults["fused"]


@needs_cpu_toolchain
def test_fused_kernels_option_is_checked():
    with pytest.raises(TypeError, match="fused_kernels must be a bool"):
        make_policy(fused_kernels="yes")
    with pytest.raises(ValueError, match="fused_kernels and compile_critic"):
        make_policy(fused_kernels=True, compile_critic=True)
    policy = make_policy(fused_kernels=True)
    assert policy.critic_target.fused_kernels and policy.critic.fused_kernels
    assert make_policy()._get_constructor_parameters()["fused_kernels"] is False
