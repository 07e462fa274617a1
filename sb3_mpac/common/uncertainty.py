"""Generic uncertainty model over next states (paper App. D.1, following RAMU).

For each transition ``(s, a, s')`` the uncertainty set ``P_{s,a}`` is sampled by drawing
``x ~ U([-eps, eps]^d)`` and mapping ``s' -> s + (s' - s)(1 + x)``: each coordinate of the state change
is scaled by a factor in ``[1 - eps, 1 + eps]``. ``eps`` is a float or a per-dimension tensor (App. D.4
scales the magnitude 0.1 by the empirical state standard deviation; that scaling is the caller's choice).
"""

from __future__ import annotations

import math

import torch as th


def check_epsilon(epsilon: float | th.Tensor, obs_dim: int) -> None:
    """
    Validate a perturbation magnitude: a finite float >= 0, or a tensor of shape () or (obs_dim,) with
    finite entries >= 0. For a tensor on an accelerator this reads its values back (a host-device
    synchronisation): call it once at set-up, not in every update.

    :param epsilon: perturbation magnitude
    :param obs_dim: observation dimension d
    """
    if isinstance(epsilon, th.Tensor):
        if epsilon.shape not in (th.Size([]), th.Size([obs_dim])):
            raise ValueError(
                f"epsilon tensor must have shape () or ({obs_dim},) (one value per state dimension), "
                f"got shape {tuple(epsilon.shape)}"
            )
        if epsilon.is_complex() or not epsilon.is_floating_point():
            raise TypeError(f"epsilon tensor must be floating point, got dtype {epsilon.dtype}")
        if not bool(th.all(th.isfinite(epsilon) & (epsilon >= 0))):
            raise ValueError(f"epsilon must be finite and >= 0 in every dimension, got {epsilon}")
        return
    if isinstance(epsilon, bool) or not isinstance(epsilon, (int, float)):
        raise TypeError(f"epsilon must be a float or a tensor, got {epsilon!r}")
    if not math.isfinite(epsilon) or epsilon < 0:
        raise ValueError(f"epsilon must be a finite float >= 0, got {epsilon!r}")


def perturb_next_states(
    obs: th.Tensor,
    next_obs: th.Tensor,
    n: int,
    epsilon: float | th.Tensor,
    generator: th.Generator | None = None,
    uniform: th.Tensor | None = None,
) -> th.Tensor:
    """
    Sample ``n`` perturbed next states per transition: ``s + (s' - s)(1 + x)``, ``x ~ U[-eps, eps]^d``
    (App. D.1), drawn from torch's global RNG unless ``generator`` or pre-drawn ``uniform`` is given.

    The values of an ``epsilon`` tensor are checked here only when it lives on the CPU (no
    host-device synchronisation in the update); validate accelerator tensors once with
    :func:`check_epsilon`.

    :param obs: (B, d) states s (any leading batch shape works)
    :param next_obs: next states s', same shape as ``obs``
    :param n: number of perturbed samples per transition (>= 1)
    :param epsilon: perturbation magnitude, float or per-dimension tensor of shape () or (d,)
    :param generator: optional torch generator for the uniform draws
    :param uniform: optional pre-drawn ``U[0, 1)`` values of shape ``(n, *obs.shape)`` (not modified);
        ``x = eps (2u - 1)``. Excludes ``generator``
    :return: (n, B, d) perturbed next states
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"Number of perturbed samples n must be an integer >= 1, got {n!r}")
    if obs.shape != next_obs.shape or obs.dim() < 1:
        raise ValueError(
            f"obs and next_obs must have the same shape (B, d), got {tuple(obs.shape)} and "
            f"{tuple(next_obs.shape)}"
        )
    if isinstance(epsilon, th.Tensor) and epsilon.device.type != "cpu":
        if epsilon.shape not in (th.Size([]), th.Size([obs.shape[-1]])):
            raise ValueError(
                f"epsilon tensor must have shape () or ({obs.shape[-1]},), got shape {tuple(epsilon.shape)}"
            )
    else:
        check_epsilon(epsilon, obs.shape[-1])
    if isinstance(epsilon, th.Tensor):
        epsilon = epsilon.to(device=obs.device, dtype=obs.dtype)  # no-op when already matching
    shape = th.Size((n, *obs.shape))
    if uniform is not None:
        if generator is not None:
            raise ValueError("give either generator or uniform (pre-drawn values), not both")
        if uniform.shape != shape:
            raise ValueError(
                f"uniform must have shape {tuple(shape)} (n, *obs.shape), got {tuple(uniform.shape)}"
            )
    delta = next_obs - obs
    # x = eps * (2u - 1), then s + delta * (1 + x), all in place on one (n, B, d) buffer.
    if uniform is None:
        out = th.rand(shape, generator=generator, device=obs.device, dtype=obs.dtype)
    else:
        out = uniform.to(device=obs.device, dtype=obs.dtype, copy=True)
    out.mul_(2.0).sub_(1.0).mul_(epsilon).add_(1.0)
    return out.mul_(delta).add_(obs)
