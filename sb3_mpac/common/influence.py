"""Influence-based state-dependent weights (paper Sec. 4.2, Eq. 9-11).

The influence of component i in state s is how much removing it changes the action gradient of the
composite critic at the policy's action (Eq. 9):

    I_i(s) = || grad_a Q(s, a) - grad_a Q_not_i(s, a) ||_2  at a = pi(s),
    Q = sum_j phi_j(s) Q_j,   Q_not_i = sum_{j != i} phi_j(s) Q_j.

The weights are ``phi(s) = softmax_i(I_i(s) / tau)`` (Eq. 10). Because ``phi`` depends on s only, the
difference of the two gradients is ``phi_i(s) grad_a Q_i(s, a)``, hence ``I_i = phi_i ||grad_a Q_i||``:
the per-head action gradients are all that is needed (:func:`per_head_action_grads` gets them in one
backward pass).

The circular dependency. ``phi`` appears on both sides of Eq. 9-10: the influences are measured under
the current weighting, and the weighting is the softmax of the influences. Two nested fixed-point
iterations resolve it:

- *Inner, per state* (this module): :func:`influence_weights` iterates
  ``phi <- softmax_i(phi_i ||grad_a Q_i|| / tau)`` for ``n_iter`` steps from ``init`` (uniform ``1/m``
  by default). The default ``n_iter=1`` measures every component's influence under the uniform
  weighting, so no component is favoured before its gradient has been seen.
- *Outer, across updates* (the algorithm): critics are trained, the weights are recomputed from the new
  critics at ``a = pi(s)`` in every update, the policy is improved against the composite of Eq. 11,
  and the next update starts again from the new critics and policy. This alternation critics <->
  weights <-> policy is the fixed-point iteration of Sec. 4.2 whose convergence App. A/B analyses.

Why one inner step by default: the uniform weighting is always a fixed point of the inner map when all
gradient norms are equal, but it is unstable once ``||grad_a Q_i|| / tau`` is large (for two equal
heads with norm ``g`` the linearised map has slope ``g / (2 tau)``). With the paper's small ``tau = 0.1``
iterating many inner steps therefore drives ``phi`` to winner-take-all (one component gets all the
weight), the opposite of Eq. 10's intent of never ignoring a component. One step keeps the weights a
smooth function of the measured gradient norms.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import torch as th


def _check_tau(tau: float) -> None:
    if isinstance(tau, bool) or not isinstance(tau, (int, float)) or not math.isfinite(tau) or tau <= 0:
        raise ValueError(f"Influence temperature tau must be a finite number > 0, got {tau!r}")


def influence_scores(action_grads: th.Tensor, phi: th.Tensor) -> th.Tensor:
    """
    Influences of Eq. 9: ``I_i = ||grad_a Q - grad_a Q_not_i||_2 = phi_i ||grad_a Q_i||_2``.

    :param action_grads: (m, B, A) per-head action gradients ``grad_a Q_i(s, a)`` at ``a = pi(s)``
    :param phi: (m, B) current weights
    :return: (m, B) influences
    """
    if action_grads.dim() != 3:
        raise ValueError(f"action_grads must have shape (m, B, A), got {tuple(action_grads.shape)}")
    if phi.shape != action_grads.shape[:2]:
        raise ValueError(
            f"phi must have shape (m, B) = {tuple(action_grads.shape[:2])}, got {tuple(phi.shape)}"
        )
    return phi * th.linalg.vector_norm(action_grads, dim=-1)


def influence_weights(
    action_grads: th.Tensor,
    tau: float = 0.1,
    n_iter: int = 1,
    init: th.Tensor | None = None,
    normalize: bool = False,
) -> th.Tensor:
    """
    Weights of Eq. 10 by the inner fixed-point iteration ``phi <- softmax_i(I_i(s; phi) / tau)``
    (see the module docstring for why one step from uniform is the default).

    With ``normalize=True`` the influences of a state are divided by their sum before the softmax,
    ``phi <- softmax_i((I_i / sum_j I_j) / tau)``, as the influence metric's source does (MacGlashan et
    al. 2022, "Value Function Decomposition for Iterative Design of Reinforcement Learning Agents"):
    the weights then depend on how the components' action gradients compare, not on their absolute
    size (which scales with the reward and 1 / (1 - gamma)); a state where every gradient is zero
    keeps uniform weights.

    :param action_grads: (m, B, A) per-head action gradients at ``a = pi(s)``
    :param tau: softmax temperature (> 0), 0.1 in the paper
    :param n_iter: number of fixed-point steps (>= 1)
    :param init: (m, B) starting weights; uniform ``1/m`` if None. Not checked for normalisation
        (that would synchronise with the device).
    :param normalize: divide the influences of each state by their sum (see above)
    :return: (m, B) weights, positive and summing to 1 over the heads for every state
    """
    _check_tau(tau)
    if not isinstance(normalize, bool):
        raise TypeError(f"normalize must be a bool, got {normalize!r}")
    if isinstance(n_iter, bool) or not isinstance(n_iter, int) or n_iter < 1:
        raise ValueError(f"n_iter must be an integer >= 1, got {n_iter!r}")
    if action_grads.dim() != 3:
        raise ValueError(f"action_grads must have shape (m, B, A), got {tuple(action_grads.shape)}")
    m, batch_size = action_grads.shape[:2]
    norms_over_tau = th.linalg.vector_norm(action_grads, dim=-1) / tau
    if init is None:
        phi = th.full((m, batch_size), 1.0 / m, device=action_grads.device, dtype=action_grads.dtype)
    else:
        if init.shape != (m, batch_size):
            raise ValueError(f"init must have shape (m, B) = {(m, batch_size)}, got {tuple(init.shape)}")
        phi = init
    for _ in range(n_iter):
        scores = phi * norms_over_tau
        if normalize:
            total = scores.sum(dim=0, keepdim=True)
            scores = th.where(total > 0, scores / total.clamp_min(th.finfo(scores.dtype).tiny), 0.0) / tau
        phi = th.softmax(scores, dim=0)
    return phi


def composite_q(q: th.Tensor, phi: th.Tensor) -> th.Tensor:
    """
    Composite critic of Eq. 11: ``sum_i phi_i(s) Q_i(s, a)``.

    :param q: (m, ..., B) per-head values, e.g. (m, N, B) for N sampled actions per state
    :param phi: (m, B) state-dependent weights, or (m,) fixed weights
    :return: (..., B)
    """
    bad_phi = q.dim() < 2 or phi.dim() not in (1, 2) or phi.shape[0] != q.shape[0]
    if bad_phi or (phi.dim() == 2 and phi.shape[1] != q.shape[-1]):
        raise ValueError(
            f"composite_q needs q of shape (m, ..., B) and phi of shape (m, B) or (m,), got q "
            f"{tuple(q.shape)} and phi {tuple(phi.shape)}"
        )
    if phi.dim() == 1:
        return th.tensordot(phi.to(q.dtype), q, dims=([0], [0]))
    return th.einsum("m...b,mb->...b", q, phi.to(q.dtype))


def fixed_weights(
    weights: Sequence[float] | np.ndarray | th.Tensor,
    m: int,
    device: th.device | str | None = None,
    dtype: th.dtype = th.float32,
) -> th.Tensor:
    """
    Validate and normalise fixed component weights (``weighting="fixed"``, as VD-Safe uses).

    The weights must be m finite, non-negative numbers with a positive sum; they are divided by their
    sum so that they sum to 1 like the softmax weights (e.g. ``[1, 1, 2] -> [0.25, 0.25, 0.5]``).
    Anything else raises ``ValueError``. Called once at set-up (it reads the values).

    :param weights: one weight per reward component
    :param m: number of reward components
    :param device: device of the result
    :param dtype: dtype of the result
    :return: (m,) weights summing to 1; broadcast with ``phi[:, None]`` or pass to :func:`composite_q`
    """
    if isinstance(weights, th.Tensor):
        values = weights.detach().cpu().double().numpy()
    else:
        try:
            values = np.asarray(weights, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"Fixed weights must be {m} numbers, got {weights!r}") from None
    if values.shape != (m,):
        raise ValueError(f"Fixed weights must be {m} numbers (one per reward component), got {weights!r}")
    if not np.all(np.isfinite(values)) or np.any(values < 0) or values.sum() <= 0:
        raise ValueError(f"Fixed weights must be finite, >= 0 and not all zero, got {weights!r}")
    return th.as_tensor(values / values.sum(), dtype=dtype, device=device)


def per_head_action_grads(
    q_fn: Callable[[th.Tensor, th.Tensor], th.Tensor],
    obs: th.Tensor,
    actions: th.Tensor,
    m: int,
    shared_actions: bool = False,
) -> th.Tensor:
    """
    Action gradients ``grad_a Q_i(s, a)`` of every head, without a Python loop over the heads.

    With ``shared_actions=False`` (cheapest: one ensemble backward), ``q_fn(obs, a)`` receives
    per-head actions ``a`` of shape (m, B, A) and must return (m, B) where head i reads only ``a[i]``
    (natural for a stacked-weight ensemble whose inputs are (m, B, d + A)). With ``shared_actions=True``
    ``q_fn`` receives (B, A) and the m gradients come from one vmapped backward
    (``is_grads_batched``), which costs m ensemble backwards. Samples must be independent (no batch
    statistics). Gradients w.r.t. the critic parameters are not computed or accumulated.

    :param q_fn: critic evaluation, see above
    :param obs: (B, d) states
    :param actions: (B, A) actions, typically the policy mean pi(s)
    :param m: number of heads q_fn returns
    :param shared_actions: calling convention of ``q_fn``
    :return: (m, B, A) detached gradients
    """
    if actions.dim() != 2:
        raise ValueError(f"actions must have shape (B, A), got {tuple(actions.shape)}")
    with th.enable_grad():
        if shared_actions:
            a = actions.detach().requires_grad_(True)
            q = q_fn(obs, a)
            _check_q_shape(q, m, actions)
            selector = th.eye(m, device=q.device, dtype=q.dtype)[:, :, None].expand(m, m, q.shape[1])
            (grads,) = th.autograd.grad(q, a, grad_outputs=selector, is_grads_batched=True)
        else:
            a = actions.detach().unsqueeze(0).expand(m, *actions.shape).clone().requires_grad_(True)
            q = q_fn(obs, a)
            _check_q_shape(q, m, actions)
            (grads,) = th.autograd.grad(q.sum(), a)
    return grads


def _check_q_shape(q: th.Tensor, m: int, actions: th.Tensor) -> None:
    if q.shape != (m, actions.shape[0]):
        raise ValueError(f"q_fn must return shape (m, B) = {(m, actions.shape[0])}, got {tuple(q.shape)}")
