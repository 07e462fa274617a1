"""The fused CPU kernels (sb3_mpac.common.cpu_kernels) equal the eager formulas; the critic and one MPAC
update with them equal the eager ones. The first test builds the kernels (about 20 s, then cached)."""

import pytest
import torch as th
import torch.nn.functional as F
from toolchain import needs_cpu_toolchain

from sb3_mpac.common import cpu_kernels
from sb3_mpac.mpac.policies import EnsembleCritic


def randomize(module):
    """Standard normal parameters: activations of order 1 everywhere (not the small final init)."""
    with th.no_grad():
        for p in module.parameters():
            p.normal_()


@needs_cpu_toolchain
def test_bias_elu_equals_eager():
    th.manual_seed(0)
    h = th.randn(3, 37, 19) * 4  # odd sizes: the vector loops' remainders; large negatives saturate
    bias = th.randn(3, 1, 19)
    expected = F.elu(h + bias)
    out = cpu_kernels.bias_elu_(h, bias)
    assert out is h  # in place
    th.testing.assert_close(h, expected, rtol=1e-6, atol=3e-7)


@needs_cpu_toolchain
def test_ln_affine_tanh_equals_eager():
    th.manual_seed(1)
    h = th.randn(4, 29, 23) * 3 + 2
    gamma, beta = th.randn(4, 1, 23), th.randn(4, 1, 23)
    expected = th.tanh(F.layer_norm(h, (23,), eps=1e-5) * gamma + beta)
    cpu_kernels.ln_affine_tanh_(h, gamma, beta, 1e-5)
    th.testing.assert_close(h, expected, rtol=1e-5, atol=2e-6)
    # A constant row: zero variance, the eps keeps it finite (layer norm gives 0, so tanh(beta))
    const = th.full((1, 2, 23), 5.0)
    cpu_kernels.ln_affine_tanh_(const, gamma[:1], beta[:1], 1e-5)
    th.testing.assert_close(const, th.tanh(beta[:1]).expand(1, 2, 23))


@needs_cpu_toolchain
def test_ln_affine_tanh_adds_the_observation_block_per_state():
    th.manual_seed(3)
    obs_block = th.randn(2, 5, 11)  # (E, B, W): one row per state
    h = th.randn(2, 3 * 5, 11)  # 3 action batches per state: row k * B + b goes with state b
    gamma, beta = th.randn(2, 1, 11), th.randn(2, 1, 11)
    full = h + obs_block.repeat(1, 3, 1)
    expected = th.tanh(F.layer_norm(full, (11,), eps=1e-5) * gamma + beta)
    th.testing.assert_close(
        cpu_kernels.ln_affine_tanh_(h, gamma, beta, 1e-5, obs=obs_block), expected, rtol=1e-5, atol=2e-6
    )
    # A member-strided block (a split of a larger one) works too
    wide = th.randn(2, 8, 11)
    part, rows = wide[:, 2:7], th.randn(2, 5, 11)
    expected = th.tanh(F.layer_norm(rows + part, (11,), eps=1e-5) * gamma + beta)
    th.testing.assert_close(
        cpu_kernels.ln_affine_tanh_(rows, gamma, beta, 1e-5, obs=part), expected, rtol=1e-5, atol=2e-6
    )
    with pytest.raises(ValueError, match="rows % B == 0"):
        cpu_kernels.ln_affine_tanh_(th.zeros(2, 7, 11), gamma, beta, 1e-5, obs=obs_block)
    with pytest.raises(ValueError, match="contiguous rows"):
        cpu_kernels.ln_affine_tanh_(th.zeros(2, 5, 11), gamma, beta, 1e-5, obs=obs_block.transpose(0, 1))


@needs_cpu_toolchain
def test_bad_inputs_are_named():
    h, bias = th.zeros(2, 4, 8), th.zeros(2, 1, 8)
    with pytest.raises(ValueError, match="contiguous float32 CPU tensor"):
        cpu_kernels.bias_elu_(h.transpose(1, 2), bias)
    with pytest.raises(ValueError, match="contiguous float32 CPU tensor .*float64"):
        cpu_kernels.bias_elu_(h.double(), bias)
    with pytest.raises(ValueError, match=r"bias must be a float32 CPU tensor of shape \(2, 1, 8\)"):
        cpu_kernels.bias_elu_(h, th.zeros(2, 8))
    with pytest.raises(ValueError, match=r"beta must be .* shape \(2, 1, 8\)"):
        cpu_kernels.ln_affine_tanh_(h, bias, th.zeros(1, 1, 8), 1e-5)


@needs_cpu_toolchain
def test_critic_with_fused_kernels_equals_eager_chunked_and_not():
    th.manual_seed(2)
    critic = EnsembleCritic(5, 2, n_heads=3, n_critics=2, net_arch=[16, 16, 16])
    randomize(critic)
    obs, actions = th.randn(8, 5), th.randn(6 * 8, 2)  # 6 action batches per state (E-step shape)
    with th.no_grad():
        for chunk in (512, 16):
            critic.max_chunk_rows = chunk
            critic.use_fused_kernels(False)
            eager = critic(obs, actions)
            critic.use_fused_kernels(True)
            fused = critic(obs, actions)
            th.testing.assert_close(fused, eager, rtol=1e-5, atol=1e-5)
            # Ordinary pairs as well (the TD targets' shape)
            th.testing.assert_close(critic(obs, actions[:8]), eager[:, :8], rtol=1e-5, atol=1e-5)
    # The autograd path is untouched: gradients still flow
    q = critic(obs, actions[:8])
    q.sum().backward()
    assert critic.first_obs.grad is not None


@needs_cpu_toolchain
def test_bias_elu_autograd_equals_eager_gradients():
    th.manual_seed(4)
    x0, bias0 = th.randn(3, 10, 7) * 2, th.randn(3, 1, 7)
    x, bias = x0.clone().requires_grad_(True), bias0.clone().requires_grad_(True)
    weights = th.randn(3, 10, 7)
    expected = F.elu(x + bias)
    (expected * weights).sum().backward()
    grads = x.grad.clone(), bias.grad.clone()
    x.grad = bias.grad = None
    fresh = x * 1.0  # a non-leaf input, as the matmul output is
    out = cpu_kernels.BiasELU.apply(fresh, bias)
    th.testing.assert_close(out, expected, rtol=1e-6, atol=3e-7)
    (out * weights).sum().backward()
    th.testing.assert_close(x.grad, grads[0], rtol=1e-5, atol=1e-6)
    th.testing.assert_close(bias.grad, grads[1], rtol=1e-5, atol=1e-6)


@needs_cpu_toolchain
def test_critic_training_path_with_fused_kernels_equals_eager():
    th.manual_seed(5)
    critic = EnsembleCritic(5, 2, n_heads=2, n_critics=2, net_arch=[16, 16, 16])
    randomize(critic)
    obs, actions = th.randn(8, 5), th.randn(8, 2, requires_grad=True)
    results = []
    for fused in (False, True):
        critic.use_fused_kernels(fused)
        critic.zero_grad()
        actions.grad = None
        q = critic(obs, actions)
        q.square().sum().backward()
        results.append((q.detach(), actions.grad.clone(), [p.grad.clone() for p in critic.parameters()]))
    (q_e, a_e, p_e), (q_f, a_f, p_f) = results
    th.testing.assert_close(q_f, q_e, rtol=1e-5, atol=1e-5)
    th.testing.assert_close(a_f, a_e, rtol=1e-4, atol=1e-5)
    for grad_f, grad_e in zip(p_f, p_e, strict=True):  # float32 rounding relative to the largest entry
        th.testing.assert_close(grad_f, grad_e, rtol=1e-4, atol=1e-5 * float(grad_e.abs().max()))


def test_a_failed_build_names_what_is_missing(monkeypatch):
    import torch.utils.cpp_extension as cpp_extension

    def no_compiler(*args, **kwargs):
        raise RuntimeError("Ninja is required to load C++ extensions")

    monkeypatch.setattr(cpu_kernels, "_module", None)
    monkeypatch.setattr(cpp_extension, "load_inline", no_compiler)
    with pytest.raises(RuntimeError, match="needs a C\\+\\+ compiler .* and ninja .*Ninja is required"):
        cpu_kernels.load()
    with pytest.raises(RuntimeError, match="fused_kernels=False"):
        EnsembleCritic(3, 1, n_heads=2, n_critics=1, net_arch=[4]).use_fused_kernels()


@needs_cpu_toolchain
def test_actor_no_grad_path_with_fused_kernels_equals_eager():
    from sb3_mpac.mpac.policies import GaussianActor

    th.manual_seed(6)
    actor = GaussianActor(5, 3, [16, 12, 12])
    randomize(actor)
    obs = th.randn(9, 5)
    with th.no_grad():
        eager = actor(obs)
        actor.fused_kernels = True
        fused = actor(obs)
    for a, b in zip(fused, eager, strict=True):
        th.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)
    # With autograd the eager modules run (gradients flow as before)
    mean, _ = actor(obs)
    mean.sum().backward()
    assert actor.latent[0].weight.grad is not None


def test_build_name_is_per_python_environment(monkeypatch):
    import sys

    name = cpu_kernels.build_name()
    assert name == cpu_kernels.build_name() and name.startswith("sb3_mpac_cpu_kernels_")
    monkeypatch.setattr(sys, "prefix", "/another/venv")
    assert cpu_kernels.build_name() != name  # two venvs on one machine keep separate builds
