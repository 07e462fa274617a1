"""Every fast no-grad path equals the plain autograd path, over many network and input shapes.

The no-grad paths of the critic (eager scratch-buffer path, fused CPU kernels) and of the actor (fused
kernels) reuse buffers across chunks and calls, so each network here sees a sequence of calls whose
shapes change (rows from 1 to several chunks, K = 1 and K > 1 action batches per state, all members
and a leading subset) and goes back to earlier shapes; every result is compared with the autograd
path of the same network (plain ``nn`` ops, no scratch buffers, no fused kernels).
"""

import pytest
import torch as th
from toolchain import HAS_CPU_TOOLCHAIN, needs_cpu_toolchain

from sb3_mpac.mpac.policies import EnsembleCritic, GaussianActor

#: 1 to 3 hidden layers, widths 16-256, equal and unequal widths
ARCHS = [[16], [64], [64, 64], [256, 256], [32, 128, 64], [256, 256, 256], [16, 200, 48]]
#: (states B, action batches K per state); with max_chunk_rows = 64 below: 1 row up to 12 chunks
CALLS = [(32, 1), (1, 1), (150, 1), (7, 3), (40, 20), (64, 1), (256, 3), (32, 1), (1, 5), (150, 1)]
PATHS = ["eager", "fused"] if HAS_CPU_TOOLCHAIN else ["eager"]


def randomize(module: th.nn.Module, seed: int) -> None:
    """
    Parameters of order 1 per unit (not the small final init), so that every layer shows in the
    output: matrices N(0, 1 / fan_in), vectors (biases, layer-norm affines) N(0, 1).
    """
    generator = th.Generator().manual_seed(seed)
    with th.no_grad():
        for p in module.parameters():
            # fan_in: (E, in, out) ensemble weights, (out, in) nn.Linear weights; 1 for vectors
            fan_in = p.shape[-2] if p.dim() == 3 else p.shape[-1] if p.dim() == 2 else 1
            p.copy_(th.randn(p.shape, generator=generator) / fan_in**0.5)


def relative_error(x: th.Tensor, reference: th.Tensor) -> float:
    return float((x - reference).norm() / reference.norm().clamp_min(1e-12))


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("arch", ARCHS, ids=lambda arch: "x".join(map(str, arch)))
def test_critic_no_grad_equals_autograd_path(arch, path):
    obs_dim, action_dim = 5, 3
    critic = EnsembleCritic(obs_dim, action_dim, n_heads=3, n_critics=2, net_arch=arch)
    randomize(critic, seed=len(arch) * 1000 + arch[0])
    critic.use_fused_kernels(path == "fused")
    generator = th.Generator().manual_seed(1)
    for call, (batch, k) in enumerate(CALLS):
        critic.max_chunk_rows = 512 if call % 3 == 2 else 64  # one chunk or many
        n_members = None if call % 2 == 0 else 4  # all members or the leading ones (reward heads)
        obs = th.randn(batch, obs_dim, generator=generator)
        actions = th.randn(k * batch, action_dim, generator=generator)
        with th.enable_grad():
            reference = critic(obs, actions, n_members=n_members).detach()
        with th.no_grad():
            fast = critic(obs, actions, n_members=n_members)
        error = relative_error(fast, reference)
        where = f"{path} path, call {call} (B={batch}, K={k}, n_members={n_members})"
        assert error < 1e-5, f"{where}: relative error {error:.2e}"


@pytest.mark.parametrize("path", PATHS)
def test_critic_no_grad_with_per_member_actions_equals_autograd_path(path):
    critic = EnsembleCritic(4, 2, n_heads=2, n_critics=2, net_arch=[64, 64])
    randomize(critic, seed=7)
    critic.use_fused_kernels(path == "fused")
    obs, actions = th.randn(9, 4), th.randn(4, 2 * 9, 2)  # one action batch per member, K = 2
    with th.enable_grad():
        reference = critic(obs, actions).detach()
    with th.no_grad():
        assert relative_error(critic(obs, actions), reference) < 1e-5


@needs_cpu_toolchain
@pytest.mark.parametrize("arch", ARCHS, ids=lambda arch: "x".join(map(str, arch)))
def test_actor_fused_no_grad_equals_autograd_path(arch):
    actor = GaussianActor(6, 3, arch)
    randomize(actor, seed=arch[-1])
    actor.fused_kernels = True
    generator = th.Generator().manual_seed(2)
    for batch in (1, 7, 256, 1280, 3, 256):
        obs = th.randn(batch, 6, generator=generator)
        with th.enable_grad():
            reference = [t.detach() for t in actor(obs)]
        with th.no_grad():
            fast = actor(obs)
        for name, x, ref in zip(("mean", "std"), fast, reference, strict=True):
            error = relative_error(x, ref)
            assert error < 1e-5, f"actor {name}, B={batch}: {error:.2e}"
