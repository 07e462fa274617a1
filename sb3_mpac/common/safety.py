"""Safety constraint handling for Eq. 13-14: CRPO switch and Lagrangian multiplier.

The budget ``B`` (Table 2: 100) bounds the undiscounted cost of a ``T``-step episode (T = 1000). The
cost critic estimates a *discounted* sum, so B is converted to the discounted scale by spreading it
evenly over the episode, ``(B / T)`` per step, and summing that per-step cost geometrically:
``(B / T) / (1 - gamma)`` (as the RAMU reference implementation: ``(100 / 1000) / (1 - 0.99) = 10``).

Everything taking tensors stays on the device: the CRPO switch is a bool tensor used with
``th.where``, never a Python ``if``.
"""

from __future__ import annotations

import math

import torch as th
import torch.nn.functional as F


def _check_real(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _check_same_shape(q_reward: th.Tensor, q_cost: th.Tensor) -> None:
    if q_reward.shape != q_cost.shape:
        raise ValueError(
            f"q_reward and q_cost must have the same shape, got {tuple(q_reward.shape)} and "
            f"{tuple(q_cost.shape)}"
        )


def discounted_budget(cost_limit: float, horizon: int = 1000, gamma: float = 0.99) -> float:
    """
    Per-episode cost budget converted to the discounted scale of the cost critic.

    :param cost_limit: budget B on the undiscounted episode cost (>= 0)
    :param horizon: episode length T (integer >= 1)
    :param gamma: discount factor, 0 < gamma < 1
    :return: ``(cost_limit / horizon) / (1 - gamma)``
    """
    cost_limit = _check_real("cost_limit", cost_limit)
    if cost_limit < 0:
        raise ValueError(f"cost_limit must be >= 0 (a per-episode cost budget), got {cost_limit!r}")
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
        raise ValueError(f"horizon must be an integer >= 1 (episode length), got {horizon!r}")
    gamma = _check_real("gamma", gamma)
    if not 0.0 < gamma < 1.0:
        raise ValueError(f"gamma must satisfy 0 < gamma < 1, got {gamma!r}")
    return (cost_limit / horizon) / (1.0 - gamma)


def crpo_use_cost(cost_estimate: th.Tensor | float, budget: th.Tensor | float) -> th.Tensor:
    """
    CRPO switch (Xu et al. 2021): optimise the cost exactly when the estimate exceeds the budget.

    :param cost_estimate: estimated discounted cost, e.g. the batch mean of the target cost critic
    :param budget: discounted budget (:func:`discounted_budget`)
    :return: bool tensor ``cost_estimate > budget`` on the estimate's device
    """
    if not isinstance(budget, th.Tensor):
        _check_real("budget", budget)
    return th.as_tensor(cost_estimate) > budget


def safe_objective(q_reward: th.Tensor, q_cost: th.Tensor, use_cost: th.Tensor) -> th.Tensor:
    """
    CRPO objective for the E-step: ``-Q_cost`` (minimise cost) in cost mode, else ``Q_reward``.

    :param q_reward: reward objective, e.g. the composite Q (N, B)
    :param q_cost: cost critic values, same shape
    :param use_cost: bool tensor from :func:`crpo_use_cost` (broadcastable)
    :return: the objective to maximise
    """
    _check_same_shape(q_reward, q_cost)
    return th.where(use_cost, -q_cost, q_reward)


def lagrangian_objective(q_reward: th.Tensor, q_cost: th.Tensor, multiplier: th.Tensor | float) -> th.Tensor:
    """
    Lagrangian objective for the E-step: ``Q_reward - lambda * Q_cost``.

    :param q_reward: reward objective, e.g. the composite Q (N, B)
    :param q_cost: cost critic values, same shape
    :param multiplier: lambda >= 0; pass ``multiplier_value(raw).detach()`` so the policy step does not
        train the multiplier
    :return: the objective to maximise
    """
    _check_same_shape(q_reward, q_cost)
    return q_reward - multiplier * q_cost


def hinge_cost(q_cost: th.Tensor, threshold: th.Tensor | float) -> th.Tensor:
    """
    The part of the cost value above a threshold, ``max(0, Q_cost - threshold)``: what a penalty on the
    state-wise constraint ``Q_c(s, a) <= threshold`` charges (zero wherever an action keeps it).

    Used by ``MPAC(cost_e_step="hinge")``, whose reward heads rank the sampled actions by
    ``Q_i - lambda * hinge_cost(Q_c, budget)``: one multiplier for the constraint at every state, as
    the state-wise constraint of Feasible Actor-Critic (Ma et al. 2021) has one per state.

    :param q_cost: cost critic values, any shape
    :param threshold: the per-state bound on the discounted cost, e.g. the discounted budget
    :return: tensor of q_cost's shape, >= 0
    """
    if not isinstance(threshold, th.Tensor):
        _check_real("threshold", threshold)
    return (q_cost - threshold).clamp(min=0.0)


def multiplier_value(raw_multiplier: th.Tensor) -> th.Tensor:
    """The Lagrange multiplier ``lambda = softplus(raw) >= 0``."""
    return F.softplus(raw_multiplier)


def multiplier_loss(
    raw_multiplier: th.Tensor, cost_estimate: th.Tensor | float, budget: th.Tensor | float
) -> th.Tensor:
    """
    Loss of the Lagrange multiplier: ``-softplus(raw) * (cost_estimate - budget)``, the violation detached.

    Its gradient w.r.t. ``raw`` is ``-sigmoid(raw) * (cost_estimate - budget)``: gradient descent raises
    lambda while the estimate exceeds the budget and lowers it (towards 0) while it is satisfied.

    :param raw_multiplier: unconstrained parameter (scalar tensor)
    :param cost_estimate: estimated discounted cost (a non-scalar estimate is averaged)
    :param budget: discounted budget
    :return: scalar loss
    """
    if not isinstance(budget, th.Tensor):
        _check_real("budget", budget)
    violation = th.as_tensor(cost_estimate).detach().mean() - budget
    return -(multiplier_value(raw_multiplier) * violation).sum()


#: Layout of the PID Lagrangian's state vector (``pid_multiplier``)
PID_INTEGRAL, PID_PREVIOUS, PID_STARTED, PID_MULTIPLIER = range(4)


def pid_initial_state(device: th.device | str | None = None) -> th.Tensor:
    """The PID Lagrangian's state before its first update: integral 0, no previous estimate, lambda 0."""
    return th.zeros(4, device=device)


def pid_multiplier(
    state: th.Tensor,
    cost_estimate: th.Tensor | float,
    budget: th.Tensor | float,
    gains: tuple[float, float, float],
    integral_clip: float | None = None,
) -> th.Tensor:
    """
    One step of the PID Lagrangian (Stooke, Achiam and Abbeel 2020, "Responsive Safety in
    Reinforcement Learning by PID Lagrangian Methods", Algorithm 2), with the integral gain inside the
    accumulator::

        delta = J_C - budget;  I = (I + K_I delta)+;  d = (J_C - J_C,prev)+
        lambda = (K_P delta + I + K_D d)+

    A plain Lagrangian is the integral term alone: lambda keeps rising for as long as the constraint
    is violated and needs as long again to come down once it is satisfied, so the policy is held back
    long after its cost has fallen. The proportional term answers the current violation at once and
    is gone as soon as the estimate is under the budget; the derivative term (only for rising cost)
    brakes a violation that is growing.

    With ``integral_clip`` c the integral takes the violation clipped to ``[-c, c]`` (anti-windup): with
    ``c = budget``, a violation many times the budget, as in the first episodes of a task whose random
    policy pays cost at every step, winds the integral no faster than a policy at cost 0 unwinds it
    (its violation is ``-budget``), so the start does not hold lambda up long after the cost is gone.

    :param state: ``(4,)`` tensor: integral, previous estimate, whether there is one (0 / 1), lambda
        (``pid_initial_state``); not modified
    :param cost_estimate: estimated discounted cost (a non-scalar estimate is averaged)
    :param budget: discounted budget
    :param gains: ``(K_P, K_I, K_D)``, each >= 0
    :param integral_clip: ``c > 0``: the integral's violation is clipped to ``[-c, c]``; ``None``: not
        clipped
    :return: the new state; its ``PID_MULTIPLIER`` entry is lambda for the next policy steps
    """
    if not isinstance(budget, th.Tensor):
        _check_real("budget", budget)
    if integral_clip is not None and not _check_real("integral_clip", integral_clip) > 0:
        raise ValueError(f"integral_clip must be > 0 (or None: no clip), got {integral_clip!r}")
    kp, ki, kd = gains
    estimate = th.as_tensor(cost_estimate, device=state.device).detach().mean().to(state.dtype)
    delta = estimate - budget
    clipped = delta if integral_clip is None else delta.clamp(-integral_clip, integral_clip)
    integral = (state[PID_INTEGRAL] + ki * clipped).clamp(min=0.0)
    rising = (estimate - state[PID_PREVIOUS]).clamp(min=0.0) * state[PID_STARTED]
    multiplier = (kp * delta + integral + kd * rising).clamp(min=0.0)
    return th.stack([integral, estimate, th.ones_like(estimate), multiplier])
