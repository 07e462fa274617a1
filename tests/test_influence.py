"""Tests of the influence-based weights (sb3_mpac.common.influence)."""

import pytest
import torch as th
from torch import nn

from sb3_mpac.common.influence import (
    composite_q,
    fixed_weights,
    influence_scores,
    influence_weights,
    per_head_action_grads,
)

OBS_DIM, ACT_DIM, M, BATCH = 3, 2, 3, 6


def _tiny_critics(seed=0, flat_head=None):
    th.manual_seed(seed)
    critics = nn.ModuleList(
        nn.Sequential(
            nn.Linear(OBS_DIM + ACT_DIM, 8),
            nn.LayerNorm(8),
            nn.Tanh(),
            nn.Linear(8, 8),
            nn.ELU(),
            nn.Linear(8, 1),
        )
        for _ in range(M)
    ).double()
    if flat_head is not None:
        with th.no_grad():  # zero the action columns: this head is flat in the action
            critics[flat_head][0].weight[:, OBS_DIM:] = 0.0
    return critics


def _q_heads(critics, obs, actions):
    """Per-head Qs (m, B); actions is (B, A) shared, or (m, B, A) per head."""
    if actions.dim() == 2:
        actions = actions.expand(M, *actions.shape)
    return th.stack([c(th.cat([obs, actions[i]], dim=-1)).squeeze(-1) for i, c in enumerate(critics)])


def _direct_eq9(critics, obs, actions, phi):
    """I_i from Eq. 9 literally: gradients of Q and Q_not_i built explicitly."""
    influences = []
    for i in range(M):
        a = actions.detach().clone().requires_grad_(True)
        q_heads = _q_heads(critics, obs, a)
        q = (phi * q_heads).sum(0)
        q_not_i = sum(phi[j] * q_heads[j] for j in range(M) if j != i)
        (grad_q,) = th.autograd.grad(q.sum(), a, retain_graph=True)
        (grad_q_not_i,) = th.autograd.grad(q_not_i.sum(), a)
        influences.append((grad_q - grad_q_not_i).norm(dim=-1))
    return th.stack(influences)


@pytest.fixture
def batch():
    gen = th.Generator().manual_seed(1)
    return (
        th.randn(BATCH, OBS_DIM, generator=gen, dtype=th.float64),
        th.randn(BATCH, ACT_DIM, generator=gen, dtype=th.float64),
    )


@pytest.mark.parametrize("shared_actions", [False, True])
def test_action_grads_match_per_head_autograd(batch, shared_actions):
    obs, actions = batch
    critics = _tiny_critics()
    grads = per_head_action_grads(lambda o, a: _q_heads(critics, o, a), obs, actions, M, shared_actions)
    assert grads.shape == (M, BATCH, ACT_DIM)
    for i in range(M):
        a = actions.clone().requires_grad_(True)
        (expected,) = th.autograd.grad(critics[i](th.cat([obs, a], -1)).sum(), a)
        th.testing.assert_close(grads[i], expected)
    assert all(p.grad is None for p in critics.parameters())


def test_influence_weights_equal_direct_eq9_and_eq10(batch):
    obs, actions = batch
    critics = _tiny_critics()
    grads = per_head_action_grads(lambda o, a: _q_heads(critics, o, a), obs, actions, M)
    tau = 0.1
    phi0 = th.full((M, BATCH), 1.0 / M, dtype=th.float64)
    direct_i = _direct_eq9(critics, obs, actions, phi0)
    th.testing.assert_close(influence_scores(grads, phi0), direct_i)
    phi1 = th.softmax(direct_i / tau, dim=0)
    th.testing.assert_close(influence_weights(grads, tau=tau), phi1)
    # Two fixed-point steps: influences re-measured under phi1.
    phi2 = th.softmax(_direct_eq9(critics, obs, actions, phi1) / tau, dim=0)
    th.testing.assert_close(influence_weights(grads, tau=tau, n_iter=2), phi2)
    th.testing.assert_close(influence_weights(grads, tau=tau, init=phi1), phi2)
    for phi in (phi1, phi2):
        th.testing.assert_close(phi.sum(0), th.ones(BATCH, dtype=th.float64))
        assert th.all(phi > 0)


def test_flat_critic_gets_less_weight(batch):
    obs, actions = batch
    critics = _tiny_critics(flat_head=1)
    grads = per_head_action_grads(lambda o, a: _q_heads(critics, o, a), obs, actions, M)
    assert th.all(grads[1] == 0)
    phi = influence_weights(grads, tau=1.0)
    assert th.all(phi[1] < phi[0]) and th.all(phi[1] < phi[2])
    assert th.all(phi[1] > 0)  # never completely ignored


def test_equal_gradients_give_uniform_weights_and_many_steps_winner_take_all():
    grads = th.ones(2, 4, 1)
    th.testing.assert_close(influence_weights(grads, tau=0.1, n_iter=50), th.full((2, 4), 0.5))
    # A slightly steeper head: one step stays smooth, many steps collapse onto it (module docstring).
    grads = th.tensor([1.0, 1.1]).reshape(2, 1, 1)
    one = influence_weights(grads, tau=0.1)
    many = influence_weights(grads, tau=0.1, n_iter=20)
    assert 0.5 < float(one[1]) < 0.7
    assert float(many[1]) > 0.99


def test_composite_q():
    q = th.arange(2 * 3 * 4, dtype=th.float32).reshape(2, 3, 4)  # (m, N, B)
    phi = th.tensor([[0.2, 0.5, 1.0, 0.0], [0.8, 0.5, 0.0, 1.0]])
    expected = th.stack([sum(phi[i] * q[i, k] for i in range(2)) for k in range(3)])
    th.testing.assert_close(composite_q(q, phi), expected)
    th.testing.assert_close(composite_q(q[:, 0], phi), expected[0])
    w = th.tensor([0.25, 0.75])
    th.testing.assert_close(composite_q(q, w), 0.25 * q[0] + 0.75 * q[1])
    with pytest.raises(ValueError, match="composite_q"):
        composite_q(q, phi[:, :3])
    with pytest.raises(ValueError, match="composite_q"):
        composite_q(q, th.ones(3, 4))


def test_fixed_weights():
    th.testing.assert_close(fixed_weights([1, 1, 2], 3), th.tensor([0.25, 0.25, 0.5]))
    th.testing.assert_close(
        fixed_weights(th.tensor([0.0, 3.0]), 2, dtype=th.float64), th.tensor([0.0, 1.0], dtype=th.float64)
    )
    for bad in ([1, 2], [1, -1, 1], [0, 0, 0], [1, float("nan"), 1], [[1, 1, 1]], "abc"):
        with pytest.raises(ValueError, match="Fixed weights must be"):
            fixed_weights(bad, 3)


def test_bad_inputs():
    grads = th.ones(3, 4, 2)
    for tau in (0, -0.1, float("inf"), "0.1", True):
        with pytest.raises(ValueError, match="tau"):
            influence_weights(grads, tau=tau)
    for n_iter in (0, -1, 1.5):
        with pytest.raises(ValueError, match="n_iter"):
            influence_weights(grads, n_iter=n_iter)
    with pytest.raises(ValueError, match=r"\(m, B, A\)"):
        influence_weights(th.ones(3, 4))
    with pytest.raises(ValueError, match="init"):
        influence_weights(grads, init=th.ones(3, 5))
    with pytest.raises(ValueError, match="phi"):
        influence_scores(grads, th.ones(3))
    with pytest.raises(ValueError, match="q_fn must return"):
        per_head_action_grads(lambda o, a: a.sum((0, 2)), th.ones(4, 1), th.ones(4, 2), 3)
    with pytest.raises(ValueError, match=r"\(B, A\)"):
        per_head_action_grads(lambda o, a: a.sum(-1), th.ones(4, 1), th.ones(4), 3)


def test_reads_no_values_back_to_host():
    # On the meta device any .item() / bool() (a host-device sync on CUDA) raises.
    meta = th.device("meta")
    grads = th.empty(3, 8, 2, device=meta)
    phi = influence_weights(grads, tau=0.1, n_iter=3)
    assert phi.shape == (3, 8) and influence_scores(grads, phi).shape == (3, 8)
    assert composite_q(th.empty(3, 20, 8, device=meta), phi).shape == (20, 8)
