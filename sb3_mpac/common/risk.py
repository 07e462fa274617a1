"""Distortion risk measures (paper App. C, Def. 3 and Eq. 26-29).

A distortion risk measure is given by a non-decreasing ``g: [0, 1] -> [0, 1]`` with ``g(0) = 0`` and
``g(1) = 1``; it is coherent iff ``g`` is concave. With ``n`` samples sorted *worst first*
``y_(1), ..., y_(n)`` the empirical risk is ``sum_i w_i y_(i)`` with ``w_i = g(i/n) - g((i-1)/n)``
(Eq. 27/28). For rewards the worst sample is the smallest one; for costs (``higher_is_worse``) it is
the largest one, so a risk-averse measure puts its weight on the highest costs.

Specs (case-insensitive): ``"expectation"`` (aliases ``"neutral"``, ``"mean"``), ``"cvar_<alpha>"``
(alpha in (0, 1]), ``"wang_<eta>"`` (any finite eta, coherent iff eta >= 0), ``"power_<a>"``
(``g(u) = u^a``, a > 0, coherent iff a <= 1), ``"dual_power_<a>"`` (``g(u) = 1 - (1 - u)^a``, a > 0,
coherent iff a >= 1).

The weights are computed once (numpy, float64) when the algorithm is set up; :func:`risk_aggregate`
is the only function of this module in the hot path and is pure torch without host synchronisation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch as th
from scipy.stats import norm

RISK_SPEC_FORMS = (
    '"expectation" (or "neutral" / "mean"), "cvar_<alpha>" with alpha in (0, 1], "wang_<eta>" with eta '
    'a finite number, "power_<a>" with a > 0, "dual_power_<a>" with a > 0'
)

_ALIASES = {"expectation": "expectation", "neutral": "expectation", "mean": "expectation"}
# Parametric families; "dual_power" must be tried before "power".
_FAMILIES = ("cvar", "wang", "dual_power", "power")


def _format_number(value: float) -> str:
    """Shortest string that parses back to ``value`` (``2.0`` -> ``"2"``, ``0.1`` -> ``"0.1"``)."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


@dataclass(frozen=True)
class DistortionRiskMeasure:
    """
    A distortion risk measure ``rho_g`` (paper Def. 3).

    :param kind: one of ``"expectation"``, ``"cvar"``, ``"wang"``, ``"power"``, ``"dual_power"``
    :param param: the family's parameter (alpha, eta or a); ``None`` for the expectation
    """

    kind: str
    param: float | None = None

    def __post_init__(self) -> None:
        if self.kind == "expectation":
            if self.param is not None:
                raise ValueError(f"The expectation takes no parameter, got param={self.param!r}")
            return
        if self.kind not in _FAMILIES:
            raise ValueError(
                f"Unknown distortion risk measure kind {self.kind!r}; valid kinds: "
                f"'expectation', {', '.join(repr(f) for f in _FAMILIES)}"
            )
        if isinstance(self.param, bool) or not isinstance(self.param, (int, float)):
            raise TypeError(f"Parameter of {self.kind!r} must be a real number, got {self.param!r}")
        param = float(self.param)
        if not math.isfinite(param):
            raise ValueError(f"Parameter of {self.kind!r} must be finite, got {param!r}")
        if self.kind == "cvar" and not 0.0 < param <= 1.0:
            raise ValueError(f"CVaR level alpha must be in (0, 1], got {param!r} ({self.kind}_{param!r})")
        if self.kind in ("power", "dual_power") and not param > 0.0:
            raise ValueError(f"Exponent a of {self.kind!r} must be > 0, got {param!r}")
        object.__setattr__(self, "param", param)

    @property
    def spec(self) -> str:
        """Canonical spec string; ``parse_risk(m.spec) == m``."""
        if self.kind == "expectation":
            return "expectation"
        return f"{self.kind}_{_format_number(self.param)}"

    @property
    def coherent(self) -> bool:
        """Whether ``g`` is concave, i.e. the measure is coherent (never favours better outcomes)."""
        if self.kind in ("expectation", "cvar"):
            return True
        if self.kind == "wang":
            return self.param >= 0.0
        if self.kind == "power":
            return self.param <= 1.0
        return self.param >= 1.0  # dual_power

    def g(self, u: float | np.ndarray) -> float | np.ndarray:
        """
        The distortion function.

        :param u: level(s) in [0, 1] (float or numpy array)
        :return: ``g(u)``, same shape (float for a scalar input)
        """
        u_arr = np.asarray(u, dtype=np.float64)
        if not np.all((u_arr >= 0.0) & (u_arr <= 1.0)):
            raise ValueError(f"Distortion levels u must lie in [0, 1], got {u!r}")
        if self.kind == "expectation":
            out = u_arr.copy()
        elif self.kind == "cvar":
            out = np.minimum(u_arr / self.param, 1.0)
        elif self.kind == "wang":
            # Phi(Phi^-1(u) + eta): ppf(0) = -inf and ppf(1) = +inf, so g(0) = 0 and g(1) = 1 exactly.
            with np.errstate(invalid="ignore"):
                out = norm.cdf(norm.ppf(u_arr) + self.param)
            out = np.where(u_arr == 0.0, 0.0, np.where(u_arr == 1.0, 1.0, out))
        elif self.kind == "power":
            out = u_arr**self.param
        else:  # dual_power
            out = 1.0 - (1.0 - u_arr) ** self.param
        return float(out) if out.ndim == 0 else out

    def weights(self, n: int) -> np.ndarray:
        """
        Weights of ``n`` samples sorted worst first (Eq. 27/28): ``w_i = g(i/n) - g((i-1)/n)``.

        :param n: number of samples (>= 1)
        :return: float64 array of shape (n,), non-negative, summing to 1
        """
        n = _check_n(n)
        levels = np.arange(n + 1, dtype=np.float64) / n
        levels[-1] = 1.0
        return np.diff(self.g(levels))

    def __str__(self) -> str:
        return self.spec


def _check_n(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"Number of samples n must be an integer >= 1, got {n!r}")
    return int(n)


def parse_risk(spec: str | DistortionRiskMeasure) -> DistortionRiskMeasure:
    """
    Parse a risk spec such as ``"cvar_0.1"``, ``"wang_0.75"`` or ``"expectation"``.

    :param spec: the spec string (case-insensitive) or an already built measure (returned as is)
    :return: the distortion risk measure
    """
    if isinstance(spec, DistortionRiskMeasure):
        return spec
    if not isinstance(spec, str):
        raise TypeError(
            f"Risk spec must be a string or DistortionRiskMeasure, got {spec!r}; valid forms: "
            f"{RISK_SPEC_FORMS}"
        )
    text = spec.strip().lower()
    if text in _ALIASES:
        return DistortionRiskMeasure(_ALIASES[text])
    for family in _FAMILIES:
        prefix = family + "_"
        if text.startswith(prefix):
            number = text[len(prefix) :]
            try:
                value = float(number)
            except ValueError:
                raise ValueError(
                    f"Malformed number {number!r} in risk spec {spec!r}; valid forms: {RISK_SPEC_FORMS}"
                ) from None
            try:
                return DistortionRiskMeasure(family, value)
            except ValueError as err:
                raise ValueError(
                    f"Invalid risk spec {spec!r}: {err}; valid forms: {RISK_SPEC_FORMS}"
                ) from None
    raise ValueError(f"Unknown risk spec {spec!r}; valid forms: {RISK_SPEC_FORMS}")


def risk_weights(
    specs: Sequence[str | DistortionRiskMeasure],
    n: int,
    device: th.device | str | None = None,
    dtype: th.dtype = th.float32,
) -> th.Tensor:
    """
    Stack the sorted-sample weights of one risk measure per head.

    :param specs: one spec (or measure) per head, cost head last by convention
    :param n: number of samples per transition
    :param device: device of the result
    :param dtype: dtype of the result
    :return: tensor of shape (H, n); row h weights head h's samples sorted worst first
    """
    if isinstance(specs, (str, DistortionRiskMeasure)) or len(specs) == 0:
        raise ValueError(f"specs must be a non-empty sequence of risk specs (one per head), got {specs!r}")
    n = _check_n(n)
    rows = np.stack([parse_risk(spec).weights(n) for spec in specs])
    return th.as_tensor(rows, dtype=dtype, device=device)


def risk_aggregate(
    samples: th.Tensor,
    weights: th.Tensor,
    higher_is_worse: th.Tensor | Sequence[bool] | None = None,
) -> th.Tensor:
    """
    Risk-aware aggregation of sampled values per head (Eq. 27 and 29).

    Each head's n samples are sorted worst first (ascending for rewards, descending where
    ``higher_is_worse``, i.e. costs) and combined with that head's weights. Instead of sorting twice,
    the samples are sorted ascending once and the cost heads' weights are reversed, which is the same sum.

    :param samples: (H, n, B) or (H, n, ...) values, e.g. target Q-values at n perturbed next states
    :param weights: (H, n) from :func:`risk_weights`
    :param higher_is_worse: (H,) bool, True for heads whose largest values are worst (costs);
        ``None`` means all heads are rewards
    :return: (H, B) (or (H, ...)) risk-aggregated values
    """
    if samples.dim() < 2:
        raise ValueError(f"samples must have shape (H, n, ...), got shape {tuple(samples.shape)}")
    if weights.shape != samples.shape[:2]:
        raise ValueError(
            f"weights must have shape (H, n) = {tuple(samples.shape[:2])} to match samples of shape "
            f"{tuple(samples.shape)}, got {tuple(weights.shape)}"
        )
    if higher_is_worse is not None:
        hiw = th.as_tensor(higher_is_worse, device=weights.device)
        if hiw.dtype != th.bool or hiw.shape != samples.shape[:1]:
            raise ValueError(
                f"higher_is_worse must be {samples.shape[0]} booleans (one per head), got {higher_is_worse!r}"
            )
        weights = th.where(hiw[:, None], weights.flip(-1), weights)
    sorted_samples = th.sort(samples, dim=1).values
    weights = weights.to(samples.dtype).reshape(*weights.shape, *([1] * (samples.dim() - 2)))
    return (sorted_samples * weights).sum(dim=1)
