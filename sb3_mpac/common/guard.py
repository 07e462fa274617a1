"""The divergence guard: nothing trains silently on garbage.

A discounted sum of per-step rewards in ``[r_min, r_max]`` lies in
``[min(r_min, 0) / (1 - gamma), max(r_max, 0) / (1 - gamma)]`` (with termination or truncation the sum
is partial, hence the 0). A TD target outside that interval (widened by a tolerance) shows a critic
that extrapolates without bound, as does a non-finite loss. :func:`target_bounds` computes the
intervals of all heads from the ranges an env declares; :func:`divergence_verdict` finds the first
update of a block that broke them, on the device, so that ``train()`` learns it with the one host
read it already does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch as th


class DivergenceError(RuntimeError):
    """Training stopped: a non-finite statistic or a TD target outside what the rewards allow."""


def target_bounds(
    ranges: Sequence[tuple[float, float] | None], gamma: float, tolerance: float | None
) -> tuple[list[float], list[float]]:
    """
    Lowest and highest TD target each head may have.

    :param ranges: per head, the per-step ``(low, high)`` of its reward (or cost), ``None`` if unknown
    :param gamma: discount factor in [0, 1)
    :param tolerance: widen each interval by this fraction of its width on both sides; ``None``
        disables the range check (all bounds infinite; non-finite values are still caught)
    :return: ``(lows, highs)``, one entry per head (``-inf`` / ``inf`` where unchecked)
    """
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must be in [0, 1) for value bounds, got {gamma!r}")
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"q_bound_tolerance must be None or a finite number >= 0, got {tolerance!r}")
    lows, highs = [], []
    for head_range in ranges:
        if head_range is None or tolerance is None:
            lows.append(-math.inf)
            highs.append(math.inf)
            continue
        low, high = (float(v) for v in head_range)
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(
                f"a reward range must be finite (low, high) with low <= high, got {head_range!r}"
            )
        q_low, q_high = min(low, 0.0) / (1.0 - gamma), max(high, 0.0) / (1.0 - gamma)
        slack = tolerance * (q_high - q_low)
        lows.append(q_low - slack)
        highs.append(q_high + slack)
    return lows, highs


def divergence_verdict(stats: th.Tensor, n_stats: int, bounds: th.Tensor) -> th.Tensor:
    """
    The first update of a block that the guard stops, and its statistics.

    :param stats: ``(G, n_stats + 2H)`` per update: ``n_stats`` statistics (any of them non-finite
        stops), then the TD targets' per-head minima ``(H,)`` and maxima ``(H,)``
    :param n_stats: number of leading statistics
    :param bounds: ``(2, H)`` lowest and highest allowed target per head (:func:`target_bounds`)
    :return: ``(1 + n_stats + 2H,)``: the index of the first bad update (``-1`` if none), then that
        update's row (the first row if none)
    """
    n_heads = bounds.shape[1]
    if stats.dim() != 2 or stats.shape[1] != n_stats + 2 * n_heads:
        raise ValueError(f"stats must have shape (G, {n_stats} + 2 * {n_heads}), got {tuple(stats.shape)}")
    t_min, t_max = stats[:, n_stats : n_stats + n_heads], stats[:, n_stats + n_heads :]
    bad = ~th.isfinite(stats).all(dim=1)
    bad |= (t_min < bounds[0]).any(dim=1) | (t_max > bounds[1]).any(dim=1)
    first = th.argmax(bad.to(th.int32))  # the first True (0 when none)
    index = th.where(bad.any(), first, -1)
    row = stats.index_select(0, first.view(1))[0]  # (indexing with a 0-d tensor would read it back)
    return th.cat([index.to(stats.dtype).view(1), row])
