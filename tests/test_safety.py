"""Tests of the CRPO switch and the Lagrangian multiplier (sb3_mpac.common.safety)."""

import pytest
import torch as th

from sb3_mpac.common.safety import (
    crpo_use_cost,
    discounted_budget,
    hinge_cost,
    lagrangian_objective,
    multiplier_loss,
    multiplier_value,
    safe_objective,
)


def test_discounted_budget():
    assert discounted_budget(100) == pytest.approx(10.0)
    assert discounted_budget(100, horizon=1000, gamma=0.99) == pytest.approx(10.0)
    assert discounted_budget(0) == 0.0
    assert discounted_budget(50, horizon=500, gamma=0.9) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"cost_limit": -1}, "cost_limit must be >= 0"),
        ({"cost_limit": float("nan")}, "cost_limit"),
        ({"cost_limit": "100"}, "cost_limit"),
        ({"cost_limit": 100, "horizon": 0}, "horizon"),
        ({"cost_limit": 100, "horizon": 10.5}, "horizon"),
        ({"cost_limit": 100, "gamma": 1.0}, "gamma"),
        ({"cost_limit": 100, "gamma": 0.0}, "gamma"),
        ({"cost_limit": 100, "gamma": -0.5}, "gamma"),
    ],
)
def test_discounted_budget_bad_input(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        discounted_budget(**kwargs)


def test_crpo_switches_exactly_when_estimate_exceeds_budget():
    budget = 10.0
    estimates = th.tensor([9.0, 9.999, 10.0, 10.001, 11.0])
    use_cost = crpo_use_cost(estimates, budget)
    assert use_cost.dtype == th.bool
    assert use_cost.tolist() == [False, False, False, True, True]
    assert bool(crpo_use_cost(th.tensor(10.5), th.tensor(10.0)))
    assert not bool(crpo_use_cost(10.0, 10.0))
    with pytest.raises(ValueError, match="budget"):
        crpo_use_cost(th.tensor(1.0), float("nan"))


def test_safe_objective_picks_cost_objective_in_cost_mode():
    q_r = th.tensor([[1.0, 2.0], [3.0, 4.0]])
    q_c = th.tensor([[5.0, 6.0], [7.0, 8.0]])
    th.testing.assert_close(safe_objective(q_r, q_c, crpo_use_cost(th.tensor(11.0), 10.0)), -q_c)
    th.testing.assert_close(safe_objective(q_r, q_c, crpo_use_cost(th.tensor(10.0), 10.0)), q_r)
    with pytest.raises(ValueError, match="same shape"):
        safe_objective(q_r, q_c[0], th.tensor(True))


def test_lagrangian_objective():
    q_r, q_c = th.tensor([1.0, 2.0]), th.tensor([0.5, 1.0])
    th.testing.assert_close(lagrangian_objective(q_r, q_c, th.tensor(2.0)), th.tensor([0.0, 0.0]))
    th.testing.assert_close(lagrangian_objective(q_r, q_c, 0.0), q_r)
    with pytest.raises(ValueError, match="same shape"):
        lagrangian_objective(q_r, q_c[:1], 1.0)


def test_hinge_cost_charges_only_the_part_above_the_threshold():
    q_c = th.tensor([[2.0, 9.9, 10.0, 13.5]])
    th.testing.assert_close(hinge_cost(q_c, 10.0), th.tensor([[0.0, 0.0, 0.0, 3.5]]))
    th.testing.assert_close(hinge_cost(q_c, th.tensor(0.0)), q_c)  # a tensor threshold; all above it
    with pytest.raises(ValueError, match="threshold must be a finite number, got nan"):
        hinge_cost(q_c, float("nan"))


@pytest.mark.parametrize("violated", [True, False])
def test_multiplier_rises_while_violated_and_falls_when_satisfied(violated):
    raw = th.nn.Parameter(th.tensor(0.0))
    optimizer = th.optim.Adam([raw], lr=0.01)
    budget = 10.0
    cost_estimate = th.tensor(12.0 if violated else 8.0, requires_grad=True)
    values = [float(multiplier_value(raw.detach()))]
    for _ in range(20):
        optimizer.zero_grad()
        multiplier_loss(raw, cost_estimate, budget).backward()
        optimizer.step()
        values.append(float(multiplier_value(raw.detach())))
    assert cost_estimate.grad is None  # the violation is detached
    steps = th.diff(th.tensor(values))
    if violated:
        assert th.all(steps > 0)
    else:
        assert th.all(steps < 0) and values[-1] >= 0


def test_multiplier_loss_gradient_sign_and_value():
    raw = th.tensor(0.3, requires_grad=True)
    loss = multiplier_loss(raw, th.tensor([11.0, 13.0]), th.tensor(10.0))  # mean estimate 12
    (grad,) = th.autograd.grad(loss, raw)
    th.testing.assert_close(loss, -th.nn.functional.softplus(th.tensor(0.3)) * 2.0)
    th.testing.assert_close(grad, -th.sigmoid(th.tensor(0.3)) * 2.0)
    with pytest.raises(ValueError, match="budget"):
        multiplier_loss(raw, 1.0, "10")


def test_reads_no_values_back_to_host():
    # On the meta device any .item() / bool() (a host-device sync on CUDA) raises.
    meta = th.device("meta")
    q = th.empty(20, 8, device=meta)
    use_cost = crpo_use_cost(th.empty((), device=meta), 10.0)
    assert use_cost.dtype == th.bool and safe_objective(q, q, use_cost).shape == (20, 8)
    assert lagrangian_objective(q, q, th.empty((), device=meta)).shape == (20, 8)
    assert multiplier_loss(th.empty((), device=meta), th.empty((), device=meta), 10.0).shape == ()


def _pid_run(estimates, gains, budget=10.0, integral_clip=None):
    from sb3_mpac.common.safety import PID_MULTIPLIER, pid_initial_state, pid_multiplier

    state, values = pid_initial_state(), []
    for estimate in estimates:
        state = pid_multiplier(state, th.tensor(estimate), budget, gains, integral_clip)
        values.append(float(state[PID_MULTIPLIER]))
    return values


def test_pid_integral_alone_is_a_slow_lagrangian_and_the_proportional_term_lets_go_at_once():
    # 100 updates 5 over the budget, then 100 updates 5 under it
    estimates = [15.0] * 100 + [5.0] * 100
    integral = _pid_run(estimates, (0.0, 0.01, 0.0))
    assert integral[99] == pytest.approx(5.0)  # 100 x 0.01 x 5
    assert integral[149] == pytest.approx(2.5)  # still held back 50 updates after the cost fell
    assert integral[199] == pytest.approx(0.0, abs=1e-6)  # clamped at 0, not negative
    pid = _pid_run(estimates, (0.5, 0.001, 0.0))
    assert pid[99] == pytest.approx(0.5 * 5 + 0.5)
    # under the budget the proportional term cancels the (small) integral at once
    assert pid[100] == 0.0
    # the proportional term alone follows the violation, never below 0
    assert _pid_run([12.0, 8.0, 10.5], (1.0, 0.0, 0.0)) == pytest.approx([2.0, 0.0, 0.5])


def test_pid_integral_clip_winds_up_no_faster_than_it_unwinds():
    # 10 updates 80 over the budget, then at cost 0 (10 under it): unclipped, the integral needs 80 updates
    # to come down; clipped to [-10, 10], as many as it went up
    estimates = [90.0] * 10 + [0.0] * 12
    plain = _pid_run(estimates, (0.0, 0.1, 0.0))
    assert plain[9] == pytest.approx(80.0) and plain[21] == pytest.approx(68.0)
    clipped = _pid_run(estimates, (0.0, 0.1, 0.0), integral_clip=10.0)
    assert clipped[9] == pytest.approx(10.0) and clipped[19] == pytest.approx(0.0, abs=1e-6)
    # the proportional term still sees the whole violation
    assert _pid_run([90.0], (1.0, 0.1, 0.0), integral_clip=10.0) == pytest.approx([80.0 + 1.0])
    with pytest.raises(ValueError, match=r"integral_clip must be > 0 \(or None: no clip\), got -1.0"):
        _pid_run([90.0], (1.0, 0.1, 0.0), integral_clip=-1.0)


def test_pid_derivative_brakes_a_rising_cost_only_and_not_on_the_first_step():
    values = _pid_run([20.0, 22.0, 25.0, 21.0], (0.0, 0.0, 1.0))
    assert values == pytest.approx([0.0, 2.0, 3.0, 0.0])


def test_pid_keeps_the_device_and_refuses_a_bad_budget():
    from sb3_mpac.common.safety import pid_initial_state, pid_multiplier

    state = pid_initial_state("meta")
    assert pid_multiplier(state, th.empty((), device="meta"), 10.0, (0.1, 0.01, 0.0)).shape == (4,)
    with pytest.raises((TypeError, ValueError)):
        pid_multiplier(pid_initial_state(), 1.0, "10", (0.1, 0.01, 0.0))
