"""MPO policy improvement pieces (Abdolmaleki et al. 2018; MPAC paper App. D.4; the RAMU reference
implementation, Queeney & Benosman 2023).

E-step. For each state, N actions are sampled from the target policy and scored by the objective
``q`` (N, B). The non-parametric improved policy weights them with ``softmax_N(q / eta)``, where the
temperature ``eta`` minimises the convex dual

    f(eta) = eta * eps + eta * mean_B[logsumexp_N(q / eta) - log N],      eta > 0,

whose minimiser makes the mean KL of the weights to the (uniform) sample distribution equal to
``eps`` when the constraint is active. Derivatives (used by :func:`solve_temperature`): with
``z = q / eta`` and ``w = softmax_N(z)``, ``f'(eta) = eps - mean_B KL(w || uniform)`` and
``d KL / d log(eta) = -Var_w(z)``, so the KL is monotone in ``eta``.

Action penalty (Abdolmaleki et al. 2020): a second E-step on ``-||a - clip(a)||_2`` with its own
temperature (KL 1e-3) keeps the unsquashed Gaussian inside the action bounds; its weights are added to
the objective's weights in :func:`mstep_nll`.

M-step. The weighted maximum likelihood fit is decoupled (Abdolmaleki et al. 2018, Sec. 4.2): the
mean is fitted under ``N(mean, std_t)`` and the std under ``N(mean_t, std)`` (``_t`` = target policy),
each with its own KL constraint to the target policy (0.01 for the mean, 1e-5 for the std, per action
dimension), enforced by Lagrangian duals ``alpha = softplus(raw)`` trained with Adam (lr 0.01):

    policy loss = mstep_nll + kl_penalty(raw_mean, kl_mean) + kl_penalty(raw_std, kl_std)
    dual loss   = kl_dual_loss(raw_mean, kl_mean, 0.01) + kl_dual_loss(raw_std, kl_std, 1e-5)

Everything here is vectorised torch without host synchronisation; ``solve_temperature`` runs a fixed
number of iterations on the device.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch as th
import torch.nn.functional as F

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def _check_positive(name: str, value: float) -> float:
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (is_number and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _check_q(q: th.Tensor) -> None:
    if q.dim() != 2:
        raise ValueError(f"q must have shape (N, B) (sampled actions x states), got {tuple(q.shape)}")


def dual_value(raw: th.Tensor) -> th.Tensor:
    """A dual variable in softplus space: ``softplus(raw) > 0``."""
    return F.softplus(raw)


def inverse_softplus(value: float) -> float:
    """The raw parameter whose softplus is ``value`` (> 0), to initialise a dual."""
    value = _check_positive("value", value)
    return value + math.log(-math.expm1(-value))


# ----------------------------------------------------------------------------------------- E-step


def temperature_dual(q: th.Tensor, eta: th.Tensor | float, epsilon: float) -> th.Tensor:
    """
    The E-step temperature dual ``eta * eps + eta * mean_B[logsumexp_N(q / eta) - log N]``.

    :param q: (N, B) objective values of N sampled actions per state
    :param eta: temperature (> 0), float or scalar tensor (differentiable)
    :param epsilon: E-step KL bound (0.1 in the paper)
    :return: scalar tensor
    """
    _check_q(q)
    _check_positive("epsilon", epsilon)
    if not isinstance(eta, th.Tensor):
        _check_positive("eta", eta)
    lse = th.logsumexp(q / eta, dim=0) - math.log(q.shape[0])
    return eta * epsilon + eta * lse.mean()


def _kl_stats(qc: th.Tensor, log_eta: th.Tensor, with_var: bool) -> tuple[th.Tensor, th.Tensor | None]:
    """
    Mean over states of KL(softmax(q / eta) || uniform) (and of Var_w(q / eta)) for each of P problems
    ``qc`` (P, N, B) at G values of log eta each (``log_eta`` (P, G)); returns (P, G) tensors.

    ``qc = q - max_N q`` is centred per state, so ``z = qc / eta <= 0`` with a 0 in every column: one
    ``exp`` without overflow and a normaliser ``S >= 1``, instead of a logsumexp and a second softmax.
    """
    z = qc.unsqueeze(1) * th.exp(-log_eta)[:, :, None, None]  # (P, G, N, B)
    e = th.exp(z)
    norm = e.sum(2)
    ez = e * z
    mean_z = ez.sum(2) / norm
    kl = (mean_z - th.log(norm)).mean(-1) + math.log(qc.shape[1])
    if not with_var:
        return kl, None
    var = ((ez * z).sum(2) / norm - mean_z.square()).clamp_min(0.0).mean(-1)
    return kl, var


def _bracket(q: th.Tensor, grid: th.Tensor, epsilon: th.Tensor) -> tuple[th.Tensor, ...]:
    """
    Bracket the root of ``g = eps - mean KL`` of each problem on its increasing log-eta grid
    (``grid`` (P, G), ``epsilon`` (P, 1)): (t_lo, t_hi, g_lo, g_hi), each (P,).
    """
    g = epsilon - _kl_stats(q, grid, with_var=False)[0]
    # g increases along the grid: the root lies between the last g < 0 and the first g >= 0.
    # (Indices stay tensors and go through gather: grid[tensor_index] would call .item(), a device sync.)
    count = (g < 0).sum(dim=1, keepdim=True)
    index = th.cat([(count - 1).clamp(min=0), count.clamp(max=grid.shape[1] - 1)], dim=1)
    t_lo, t_hi = grid.gather(1, index).unbind(1)
    g_lo, g_hi = g.gather(1, index).unbind(1)
    return t_lo, t_hi, g_lo, g_hi


def solve_temperature(
    q: th.Tensor,
    epsilon: float,
    eta_init: th.Tensor | float,
    eta_min: float = 1e-6,
    eta_max: float = 1e6,
    n_grid: int = 8,
    n_rounds: int = 2,
    n_newton: int = 3,
    local_width: float = 1.0,
) -> th.Tensor:
    """
    Minimise :func:`temperature_dual` over ``eta`` in ``[eta_min, eta_max]`` on the device.

    The minimiser is the root of ``f'(eta) = eps - mean KL(eta)``, which is increasing in ``log eta``.
    Fixed work, no host synchronisation:

    1. bracket the root on a grid in ``log eta``: ``n_grid`` points spanning the bounds plus
       ``n_grid`` points within ``+-local_width`` of ``log eta_init`` (the warm start: when the optimum
       moved little since the last update, the bracket is already narrow); then ``n_rounds - 1``
       further grids of ``n_grid`` points inside the bracket;
    2. ``n_newton`` Newton steps on ``f'`` in ``log eta`` from the secant point of the bracket,
       safeguarded by bisection whenever a step leaves the bracket.

    If the constraint is inactive (even ``eta_min`` gives a KL below ``eps``, e.g. all actions have equal
    values) the result is ``eta_min``; if the KL exceeds ``eps`` up to ``eta_max``, it is ``eta_max``.
    :func:`solve_temperatures` solves several such problems in the same kernels.

    :param q: (N, B) objective values (no gradient is taken)
    :param epsilon: E-step KL bound (> 0)
    :param eta_init: warm start (> 0), float or scalar tensor, e.g. the last update's temperature
    :param eta_min: lower bound on eta
    :param eta_max: upper bound on eta
    :param n_grid: points per bracketing grid (>= 2)
    :param n_rounds: bracketing rounds (>= 1)
    :param n_newton: safeguarded Newton steps (>= 0)
    :param local_width: half-width in log eta of the warm-start grid (> 0)
    :return: scalar tensor, the temperature, on q's device and dtype
    """
    _check_q(q)
    if not isinstance(eta_init, th.Tensor):
        _check_positive("eta_init", eta_init)
        eta_init = q.new_full((1,), float(eta_init))
    return solve_temperatures(
        q.unsqueeze(0),
        [epsilon],
        eta_init.reshape(1),
        eta_min=eta_min,
        eta_max=eta_max,
        n_grid=n_grid,
        n_rounds=n_rounds,
        n_newton=n_newton,
        local_width=local_width,
    )[0]


def solve_temperatures(
    q: th.Tensor,
    epsilons: Sequence[float],
    eta_init: th.Tensor,
    eta_min: float = 1e-6,
    eta_max: float = 1e6,
    n_grid: int = 8,
    n_rounds: int = 2,
    n_newton: int = 3,
    local_width: float = 1.0,
) -> th.Tensor:
    """
    :func:`solve_temperature` for P problems at once (e.g. the objective's and the action penalty's
    E-steps of one update): the same computation, one set of kernels for all of them.

    :param q: (P, N, B) objective values
    :param epsilons: P KL bounds (> 0)
    :param eta_init: (P,) warm starts (> 0)
    :return: (P,) temperatures, on q's device and dtype
    """
    if q.dim() != 3:
        raise ValueError(
            f"q must have shape (P, N, B) (problems x sampled actions x states), got {tuple(q.shape)}"
        )
    if len(epsilons) != q.shape[0] or tuple(eta_init.shape) != (q.shape[0],):
        raise ValueError(
            f"need one epsilon and one eta_init per problem: q has {q.shape[0]}, got {len(epsilons)} "
            f"epsilons and eta_init of shape {tuple(eta_init.shape)}"
        )
    for epsilon in epsilons:
        _check_positive("epsilon", epsilon)
    _check_positive("eta_min", eta_min)
    _check_positive("local_width", local_width)
    if _check_positive("eta_max", eta_max) <= eta_min:
        raise ValueError(f"eta_max must exceed eta_min, got eta_min={eta_min!r}, eta_max={eta_max!r}")
    for name, value, low in (("n_grid", n_grid, 2), ("n_rounds", n_rounds, 1), ("n_newton", n_newton, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    with th.no_grad():
        q = q.detach()
        q = q - q.amax(dim=1, keepdim=True)  # centred per state, see _kl_stats
        # (filled on the device, not copied from the host: also inside a CUDA graph capture)
        eps = th.cat([q.new_full((1,), float(e)) for e in epsilons]).unsqueeze(1)  # (P, 1)
        lo, hi = math.log(eta_min), math.log(eta_max)
        t0 = eta_init.to(dtype=q.dtype, device=q.device).log().clamp(lo, hi)
        unit = th.linspace(0.0, 1.0, n_grid, dtype=q.dtype, device=q.device)
        local = (t0[:, None] + local_width * (2.0 * unit - 1.0)).clamp(lo, hi)
        grid = th.cat([(lo + (hi - lo) * unit).expand_as(local), local], dim=1)
        t_lo, t_hi, g_lo, g_hi = _bracket(q, th.sort(grid, dim=1).values, eps)
        for _ in range(n_rounds - 1):
            t_lo, t_hi, g_lo, g_hi = _bracket(q, th.lerp(t_lo[:, None], t_hi[:, None], unit), eps)
        # Secant point of the bracket (its lower end when degenerate), then safeguarded Newton.
        denom = g_hi - g_lo
        frac = th.where(denom > 0, -g_lo / th.where(denom > 0, denom, 1.0), 0.0).clamp(0.0, 1.0)
        t = th.lerp(t_lo, t_hi, frac)
        for _ in range(n_newton):
            kl, var = _kl_stats(q, t[:, None], with_var=True)
            g = eps[:, 0] - kl[:, 0]
            t_lo = th.where(g < 0, t, t_lo)
            t_hi = th.where(g >= 0, t, t_hi)
            t_new = t - g / var[:, 0]
            inside = th.isfinite(t_new) & (t_new >= t_lo) & (t_new <= t_hi)
            t = th.where(inside, t_new, 0.5 * (t_lo + t_hi))
        return t.exp().clamp(eta_min, eta_max)


def e_step_weights(q: th.Tensor, eta: th.Tensor | float) -> th.Tensor:
    """
    Non-parametric E-step weights ``softmax_N(q / eta)`` (no gradient).

    :param q: (N, B) objective values of N sampled actions per state
    :param eta: temperature (> 0)
    :return: (N, B) weights, summing to 1 over the N actions of each state
    """
    _check_q(q)
    if not isinstance(eta, th.Tensor):
        _check_positive("eta", eta)
    with th.no_grad():
        return th.softmax(q.detach() / eta, dim=0)


def mixture_e_step_weights(q: th.Tensor, eta: th.Tensor, mix: th.Tensor) -> th.Tensor:
    """
    E-step weights of several objectives mixed per state, as multi-objective MPO does (MO-MPO,
    Abdolmaleki et al. 2020): each objective k has its own non-parametric improvement
    ``q_k(a|s) = softmax_N(Q_k(s, a) / eta_k)`` (its temperature solved for its own KL bound), and the
    M-step fits ``sum_k mix_k(s) q_k(a|s)``. Unlike one E-step on ``sum_k mix_k Q_k``, an objective with
    a large spread of values over the sampled actions cannot cancel another's preference: each moves
    the fit by a KL-bounded step of its own, in proportion to its weight.

    :param q: (P, N, B) values of the N sampled actions per state, for P objectives (higher is better)
    :param eta: (P,) temperatures (> 0)
    :param mix: (P, B) weights of the objectives per state (>= 0, summing to 1 over P)
    :return: (N, B) weights, summing to 1 over the N actions of each state
    """
    if q.dim() != 3 or tuple(eta.shape) != (q.shape[0],) or tuple(mix.shape) != (q.shape[0], q.shape[2]):
        raise ValueError(
            f"need q (P, N, B), eta (P,) and mix (P, B); got q {tuple(q.shape)}, eta {tuple(eta.shape)} "
            f"and mix {tuple(mix.shape)}"
        )
    with th.no_grad():
        per_objective = th.softmax(q.detach() / eta[:, None, None], dim=1)
        return (per_objective * mix.unsqueeze(1)).sum(dim=0)


def action_penalty(
    actions: th.Tensor,
    low: th.Tensor | np.ndarray | float,
    high: th.Tensor | np.ndarray | float,
) -> th.Tensor:
    """
    Action-penalisation objective ``-||a - clip(a, low, high)||_2`` (0 inside the bounds).

    :param actions: (N, B, A) sampled (unsquashed) actions
    :param low: lower action bound, float or (A,); pass device tensors in the hot path
    :param high: upper action bound, float or (A,)
    :return: (N, B) penalty objective (<= 0)
    """
    scalars = all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in (low, high))
    if scalars:  # fast path: no bound tensors at all
        if not low <= high:
            raise ValueError(f"Action bounds must satisfy low <= high, got low={low!r}, high={high!r}")
        return -th.linalg.vector_norm(actions - th.clamp(actions, low, high), dim=-1)
    bounds = []
    for name, bound in (("low", low), ("high", high)):
        if not isinstance(bound, th.Tensor):
            bound = th.as_tensor(np.asarray(bound, dtype=np.float64))
        if bound.dim() > 1 or (bound.dim() == 1 and bound.shape[0] != actions.shape[-1]):
            raise ValueError(
                f"{name} must be a float or have shape ({actions.shape[-1]},), got {tuple(bound.shape)}"
            )
        bounds.append(bound)
    low_t, high_t = bounds
    # Values are checked where they are on the host (accelerator tensors: check once at set-up).
    if low_t.device.type == "cpu" and high_t.device.type == "cpu" and not bool(th.all(low_t <= high_t)):
        raise ValueError(f"Action bounds must satisfy low <= high, got low={low!r}, high={high!r}")
    low_t = low_t.to(device=actions.device, dtype=actions.dtype)
    high_t = high_t.to(device=actions.device, dtype=actions.dtype)
    return -th.linalg.vector_norm(actions - th.clamp(actions, low_t, high_t), dim=-1)


# ----------------------------------------------------------------------------------------- M-step


def decoupled_kl(
    mean_t: th.Tensor, std_t: th.Tensor, mean: th.Tensor, std: th.Tensor
) -> tuple[th.Tensor, th.Tensor]:
    """
    Per-dimension KL of the target Gaussian to the mean-only and std-only updated Gaussians.

    ``kl_mean = KL(N(mean_t, std_t) || N(mean, std_t)) = (mean - mean_t)^2 / (2 std_t^2)`` and
    ``kl_std = KL(N(mean_t, std_t) || N(mean_t, std)) = log(std / std_t) + std_t^2 / (2 std^2) - 1/2``.
    The target quantities are treated as constants (detached).

    :param mean_t: (B, A) target policy mean
    :param std_t: (B, A) target policy std
    :param mean: (B, A) online policy mean
    :param std: (B, A) online policy std
    :return: ``(kl_mean, kl_std)``, each (B, A)
    """
    if not mean_t.shape == std_t.shape == mean.shape == std.shape:
        raise ValueError(
            f"mean_t, std_t, mean, std must share one shape (B, A), got {tuple(mean_t.shape)}, "
            f"{tuple(std_t.shape)}, {tuple(mean.shape)}, {tuple(std.shape)}"
        )
    mean_t, std_t = mean_t.detach(), std_t.detach()
    kl_mean = 0.5 * ((mean - mean_t) / std_t).square()
    ratio = std_t / std
    kl_std = 0.5 * (ratio.square() - 1.0) - th.log(ratio)
    return kl_mean, kl_std


def _gaussian_log_prob(actions: th.Tensor, mean: th.Tensor, std: th.Tensor) -> th.Tensor:
    """Diagonal Gaussian log-density summed over the action dimension: (N, B, A) -> (N, B)."""
    log_density = -0.5 * ((actions - mean) / std).square() - th.log(std)
    return log_density.sum(-1) - _LOG_SQRT_2PI * actions.shape[-1]


def mstep_nll(
    actions: th.Tensor,
    weights: th.Tensor,
    mean: th.Tensor,
    std: th.Tensor,
    mean_t: th.Tensor,
    std_t: th.Tensor,
) -> th.Tensor:
    """
    Decoupled weighted maximum-likelihood loss of the M-step:
    ``-mean_B sum_N w [log N(a; mean, std_t) + log N(a; mean_t, std)]``.

    Gradients reach ``mean`` through the first term and ``std`` through the second; actions, weights
    and target quantities are detached. For the action penalty pass the sum of both E-steps' weights.

    :param actions: (N, B, A) sampled actions
    :param weights: (N, B) E-step weights
    :param mean: (B, A) online mean
    :param std: (B, A) online std
    :param mean_t: (B, A) target mean
    :param std_t: (B, A) target std
    :return: scalar loss
    """
    if actions.dim() != 3 or weights.shape != actions.shape[:2] or mean.shape != actions.shape[1:]:
        raise ValueError(
            f"mstep_nll needs actions (N, B, A), weights (N, B), mean/std (B, A), got actions "
            f"{tuple(actions.shape)}, weights {tuple(weights.shape)}, mean {tuple(mean.shape)}"
        )
    if not std.shape == mean_t.shape == std_t.shape == mean.shape:
        raise ValueError(
            f"mean, std, mean_t, std_t must share one shape (B, A), got {tuple(mean.shape)}, "
            f"{tuple(std.shape)}, {tuple(mean_t.shape)}, {tuple(std_t.shape)}"
        )
    actions, weights = actions.detach(), weights.detach()
    mean_t, std_t = mean_t.detach(), std_t.detach()
    log_prob = _gaussian_log_prob(actions, mean, std_t) + _gaussian_log_prob(actions, mean_t, std)
    return -(weights * log_prob).sum(0).mean()


def _mean_kl_like(raw_dual: th.Tensor, kl: th.Tensor) -> th.Tensor:
    """Reduce (B, A) KLs to the dual's shape: per dimension for (A,) duals, summed over A for scalars."""
    if raw_dual.dim() == 0:
        return kl.sum(-1).mean()
    if kl.shape[-raw_dual.dim() :] != raw_dual.shape:
        raise ValueError(
            f"kl of shape {tuple(kl.shape)} does not end with the dual's shape {tuple(raw_dual.shape)}"
        )
    return kl.reshape(-1, *raw_dual.shape).mean(0)


def kl_penalty(raw_dual: th.Tensor, kl: th.Tensor) -> th.Tensor:
    """
    Policy-side KL term ``sum(alpha.detach() * mean_B kl)`` with ``alpha = softplus(raw_dual)``.

    :param raw_dual: () or (A,) raw dual (per-dimension constraints for (A,))
    :param kl: (B, A) KL from :func:`decoupled_kl`
    :return: scalar loss (gradient flows to the policy through ``kl``)
    """
    return (dual_value(raw_dual).detach() * _mean_kl_like(raw_dual, kl)).sum()


def kl_dual_loss(raw_dual: th.Tensor, kl: th.Tensor, epsilon: float) -> th.Tensor:
    """
    Loss of a KL dual: ``sum(alpha * (epsilon - mean_B kl.detach()))``, ``alpha = softplus(raw_dual)``.

    Gradient descent raises ``alpha`` while the KL exceeds ``epsilon`` and lowers it otherwise.

    :param raw_dual: () or (A,) raw dual parameter
    :param kl: (B, A) KL from :func:`decoupled_kl`
    :param epsilon: KL bound (> 0): 0.01 for the mean, 1e-5 for the std (App. D.4)
    :return: scalar loss (gradient flows to ``raw_dual`` only)
    """
    _check_positive("epsilon", epsilon)
    return (dual_value(raw_dual) * (epsilon - _mean_kl_like(raw_dual, kl.detach()))).sum()
