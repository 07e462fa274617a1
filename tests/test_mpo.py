"""Tests of the MPO pieces (sb3_mpac.common.mpo)."""

import math

import numpy as np
import pytest
import torch as th
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp
from torch.distributions import Normal, kl_divergence

from sb3_mpac.common.mpo import (
    action_penalty,
    decoupled_kl,
    dual_value,
    e_step_weights,
    inverse_softplus,
    kl_dual_loss,
    kl_penalty,
    mstep_nll,
    solve_temperature,
    solve_temperatures,
    temperature_dual,
)


def _random_q(seed, n=20, b=64, scale=1.0, dtype=th.float64):
    gen = th.Generator().manual_seed(seed)
    per_state = 5.0 * th.randn(1, b, generator=gen, dtype=dtype)  # softmax is shift-invariant per state
    return scale * (th.randn(n, b, generator=gen, dtype=dtype) + per_state)


def _scipy_eta(q, epsilon):
    q_np = q.double().numpy()

    def dual(eta):
        return eta * epsilon + eta * np.mean(logsumexp(q_np / eta, axis=0) - math.log(q_np.shape[0]))

    options = {"xatol": 1e-12, "maxiter": 5000}
    res = minimize_scalar(dual, bounds=(1e-6, 1e6), method="bounded", options=options)
    return res.x, res.fun, dual


def _mean_kl_to_uniform(w):
    return float((w * (w * w.shape[0]).log()).sum(0).mean())


def test_temperature_dual_formula():
    q = _random_q(0, n=4, b=3)
    eta, eps = 0.7, 0.1
    expected = eta * eps + eta * np.mean(logsumexp(q.numpy() / eta, axis=0) - math.log(4))
    assert float(temperature_dual(q, eta, eps)) == pytest.approx(expected, rel=1e-12)
    eta_t = th.tensor(eta, dtype=th.float64, requires_grad=True)
    (grad,) = th.autograd.grad(temperature_dual(q, eta_t, eps), eta_t)
    # f'(eta) = eps - mean KL(softmax(q / eta) || uniform) (module docstring).
    assert float(grad) == pytest.approx(eps - _mean_kl_to_uniform(th.softmax(q / eta, 0)), rel=1e-9)


@pytest.mark.parametrize("seed, scale", [(0, 1.0), (1, 1e-3), (2, 1e3), (3, 30.0), (4, 0.05)])
@pytest.mark.parametrize("epsilon", [0.1, 1e-3])
def test_solve_temperature_matches_scipy(seed, scale, epsilon):
    q = _random_q(seed, scale=scale)
    eta_ref, dual_ref, dual = _scipy_eta(q, epsilon)
    for eta_init in (1.0, eta_ref * 1.5, 1e-5, 1e5):  # cold, warm, far-off starts
        eta = solve_temperature(q, epsilon, eta_init)
        assert eta.shape == () and eta.dtype == th.float64
        assert float(eta) == pytest.approx(eta_ref, rel=1e-6)
        assert dual(float(eta)) <= dual_ref + 1e-9 * abs(dual_ref)
    # The constraint is active: the E-step weights' KL to uniform is epsilon.
    w = e_step_weights(q, solve_temperature(q, epsilon, th.tensor(1.0, dtype=th.float64)))
    assert _mean_kl_to_uniform(w) == pytest.approx(epsilon, rel=1e-6)


def test_solve_temperature_float32_and_tensor_warm_start():
    q = _random_q(5, dtype=th.float32)
    eta_ref, _, _ = _scipy_eta(q, 0.1)
    eta = solve_temperature(q, 0.1, th.tensor(2.0))
    assert eta.dtype == th.float32
    assert float(eta) == pytest.approx(eta_ref, rel=1e-3)


def test_solve_temperature_inactive_constraint_hits_bounds():
    # Equal action values: the KL is 0 for every eta, the dual eta*eps + mean(q) is minimal at eta_min.
    q = th.ones(20, 8, dtype=th.float64)
    assert float(solve_temperature(q, 0.1, 1.0)) == pytest.approx(1e-6)
    # eps above the largest possible KL (log N): minimum at the lower bound too.
    assert float(solve_temperature(_random_q(6), 5.0, 1.0, eta_min=1e-4)) == pytest.approx(1e-4)
    # A tiny upper bound binds.
    assert float(solve_temperature(_random_q(7), 0.1, 1.0, eta_max=1e-3)) == pytest.approx(1e-3)


def test_e_step_weights():
    q = _random_q(8, n=5, b=4).requires_grad_(True)
    w = e_step_weights(q, 0.5)
    assert not w.requires_grad
    th.testing.assert_close(w.sum(0), th.ones(4, dtype=th.float64))
    th.testing.assert_close(w, th.exp(q / 0.5 - th.logsumexp(q / 0.5, 0)).detach())
    # Best action gets the most weight.
    assert th.equal(w.argmax(0), q.argmax(0))


def test_action_penalty():
    actions = th.tensor([[[0.5, -0.5], [2.0, 0.0]], [[1.0, -3.0], [-2.0, 3.0]]])  # (N=2, B=2, A=2)
    pen = action_penalty(actions, -1.0, 1.0)
    expected = -th.tensor([[0.0, 1.0], [2.0, math.sqrt(1.0 + 4.0)]])
    th.testing.assert_close(pen, expected)
    pen_dims = action_penalty(actions, np.array([-1.0, -4.0]), th.tensor([1.0, 2.0]))
    th.testing.assert_close(pen_dims, -th.tensor([[0.0, 1.0], [0.0, math.sqrt(1.0 + 1.0)]]))
    with pytest.raises(ValueError, match="low <= high"):
        action_penalty(actions, 1.0, -1.0)
    with pytest.raises(ValueError, match=r"\(2,\)"):
        action_penalty(actions, th.zeros(3), 1.0)


def test_decoupled_kl_matches_torch_distributions():
    gen = th.Generator().manual_seed(9)
    mean_t, mean = th.randn(2, 5, 3, generator=gen, dtype=th.float64)
    std_t, std = 0.1 + th.rand(2, 5, 3, generator=gen, dtype=th.float64)
    kl_mean, kl_std = decoupled_kl(mean_t, std_t, mean, std)
    th.testing.assert_close(kl_mean, kl_divergence(Normal(mean_t, std_t), Normal(mean, std_t)))
    th.testing.assert_close(kl_std, kl_divergence(Normal(mean_t, std_t), Normal(mean_t, std)))
    zero_mean, zero_std = decoupled_kl(mean_t, std_t, mean_t, std_t)
    assert th.all(zero_mean == 0) and th.allclose(zero_std, th.zeros_like(zero_std))
    with pytest.raises(ValueError, match="share one shape"):
        decoupled_kl(mean_t, std_t, mean[:, :2], std)


def test_mstep_nll_value_and_decoupled_gradients():
    gen = th.Generator().manual_seed(10)
    n, b, a = 4, 3, 2
    actions = th.randn(n, b, a, generator=gen, dtype=th.float64)
    weights = th.softmax(th.randn(n, b, generator=gen, dtype=th.float64), 0)
    mean_t = th.randn(b, a, generator=gen, dtype=th.float64)
    std_t = 0.5 + th.rand(b, a, generator=gen, dtype=th.float64)
    mean = (mean_t + 0.1).requires_grad_(True)
    std = (std_t * 1.2).requires_grad_(True)
    loss = mstep_nll(actions, weights, mean, std, mean_t, std_t)
    lp_mean = Normal(mean, std_t).log_prob(actions).sum(-1)
    lp_std = Normal(mean_t, std).log_prob(actions).sum(-1)
    expected = -(weights * (lp_mean + lp_std)).sum(0).mean()
    th.testing.assert_close(loss, expected)
    g_mean, g_std = th.autograd.grad(loss, (mean, std))
    # The mean is fitted only under N(mean, std_t), the std only under N(mean_t, std).
    (e_mean,) = th.autograd.grad(-(weights * lp_mean).sum(0).mean(), mean, retain_graph=True)
    (e_std,) = th.autograd.grad(-(weights * lp_std).sum(0).mean(), std)
    th.testing.assert_close(g_mean, e_mean)
    th.testing.assert_close(g_std, e_std)
    with pytest.raises(ValueError, match="mstep_nll needs"):
        mstep_nll(actions, weights[:, :2], mean, std, mean_t, std_t)
    with pytest.raises(ValueError, match="share one shape"):
        mstep_nll(actions, weights, mean, std[:, :1], mean_t, std_t)


@pytest.mark.parametrize("violated", [True, False])
@pytest.mark.parametrize("dual_shape", [(), (3,)])
def test_kl_dual_rises_while_kl_exceeds_bound(violated, dual_shape):
    raw = th.nn.Parameter(th.full(dual_shape, inverse_softplus(1.0)))
    optimizer = th.optim.Adam([raw], lr=0.01)
    epsilon = 0.01
    kl = th.full((8, 3), 0.02 if violated else 0.001)  # (B, A); summed over A for a scalar dual
    before = dual_value(raw.detach()).clone()
    for _ in range(10):
        optimizer.zero_grad()
        kl_dual_loss(raw, kl, epsilon).backward()
        optimizer.step()
    after = dual_value(raw.detach())
    assert th.all(after > before) if violated else th.all(after < before)


def test_kl_penalty_gradients_go_to_policy_only():
    raw = th.tensor([0.0, 1.0], requires_grad=True)
    kl = th.tensor([[0.1, 0.2], [0.3, 0.4]], requires_grad=True)
    penalty = kl_penalty(raw, kl)
    alpha = th.nn.functional.softplus(raw.detach())
    th.testing.assert_close(penalty, (alpha * kl.detach().mean(0)).sum())
    g_raw, g_kl = th.autograd.grad(penalty, (raw, kl), allow_unused=True)
    assert g_raw is None
    th.testing.assert_close(g_kl, alpha.expand(2, 2) / 2)
    (g_kl_dual,) = th.autograd.grad(kl_dual_loss(raw, kl, 0.01), raw)
    th.testing.assert_close(g_kl_dual, th.sigmoid(raw.detach()) * (0.01 - kl.detach().mean(0)))
    with pytest.raises(ValueError, match="dual's shape"):
        kl_penalty(th.zeros(3), kl)


def test_inverse_softplus():
    for value in (1e-3, 1.0, 20.0):
        assert float(dual_value(th.tensor(inverse_softplus(value), dtype=th.float64))) == pytest.approx(value)


@pytest.mark.parametrize(
    "call, fragment",
    [
        (lambda q: solve_temperature(q, 0.0, 1.0), "epsilon"),
        (lambda q: solve_temperature(q, -0.1, 1.0), "epsilon"),
        (lambda q: solve_temperature(q, float("nan"), 1.0), "epsilon"),
        (lambda q: solve_temperature(q, 0.1, 0.0), "eta_init"),
        (lambda q: solve_temperature(q, 0.1, 1.0, eta_min=1.0, eta_max=0.5), "eta_max must exceed"),
        (lambda q: solve_temperature(q, 0.1, 1.0, n_grid=1), "n_grid"),
        (lambda q: solve_temperature(q, 0.1, 1.0, n_rounds=0), "n_rounds"),
        (lambda q: solve_temperature(q, 0.1, 1.0, n_newton=-1), "n_newton"),
        (lambda q: solve_temperature(q[0], 0.1, 1.0), r"\(N, B\)"),
        (lambda q: solve_temperatures(q, [0.1], th.ones(1)), r"\(P, N, B\)"),
        (lambda q: solve_temperatures(q[None], [0.1, 0.2], th.ones(1)), "one epsilon and one eta_init per"),
        (lambda q: solve_temperatures(q[None], [0.1], th.ones(2)), r"eta_init of shape \(2,\)"),
        (lambda q: solve_temperatures(q[None], [0.0], th.ones(1)), "epsilon"),
        (lambda q: temperature_dual(q, -1.0, 0.1), "eta"),
        (lambda q: temperature_dual(q, 1.0, "0.1"), "epsilon"),
        (lambda q: e_step_weights(q, 0.0), "eta"),
        (lambda q: e_step_weights(q[None], 1.0), r"\(N, B\)"),
        (lambda q: kl_dual_loss(th.zeros(()), th.zeros(2, 2), 0.0), "epsilon"),
        (lambda q: inverse_softplus(-1.0), "value"),
    ],
)
def test_bad_inputs(call, fragment):
    with pytest.raises(ValueError, match=fragment):
        call(_random_q(11, n=4, b=3))


def test_hot_path_reads_no_values_back_to_host():
    # On the meta device any .item() / bool() / tensor indexing (a host-device sync on CUDA) raises.
    meta = th.device("meta")

    def e(*shape):
        return th.empty(*shape, device=meta)

    q = e(20, 8)
    assert solve_temperatures(e(2, 20, 8), [0.1, 1e-3], e(2)).shape == (2,)
    assert solve_temperature(q, 0.1, e(())).shape == ()
    assert solve_temperature(q, 0.1, 1.0).shape == ()
    assert temperature_dual(q, e(()), 0.1).shape == ()
    assert e_step_weights(q, e(())).shape == (20, 8)
    assert action_penalty(e(20, 8, 2), e(2), e(2)).shape == (20, 8)
    assert action_penalty(e(20, 8, 2), -1.0, 1.0).shape == (20, 8)
    kl_mean, kl_std = decoupled_kl(e(8, 2), e(8, 2), e(8, 2), e(8, 2))
    assert mstep_nll(e(20, 8, 2), q, e(8, 2), e(8, 2), e(8, 2), e(8, 2)).shape == ()
    assert kl_dual_loss(e(2), kl_mean, 0.01).shape == () and kl_penalty(e(()), kl_std).shape == ()


def test_solve_temperatures_equals_separate_solves_and_scipy():
    # Two problems of different scales and bounds, warm-started differently, solved in one call
    q_a, q_b = _random_q(21, scale=3.0), _random_q(22, scale=0.05)
    eta_init = th.tensor([0.5, 20.0], dtype=th.float64)
    both = solve_temperatures(th.stack([q_a, q_b]), [0.1, 1e-3], eta_init)
    assert both.shape == (2,)
    th.testing.assert_close(both[0], solve_temperature(q_a, 0.1, eta_init[0]), rtol=1e-12, atol=0)
    th.testing.assert_close(both[1], solve_temperature(q_b, 1e-3, eta_init[1]), rtol=1e-12, atol=0)
    assert float(both[0]) == pytest.approx(_scipy_eta(q_a, 0.1)[0], rel=1e-6)
    assert float(both[1]) == pytest.approx(_scipy_eta(q_b, 1e-3)[0], rel=1e-6)
