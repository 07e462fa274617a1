"""Tests of the distortion risk measures (sb3_mpac.common.risk)."""

import math

import numpy as np
import pytest
import torch as th
from scipy.stats import norm

from sb3_mpac.common.risk import (
    RISK_SPEC_FORMS,
    DistortionRiskMeasure,
    parse_risk,
    risk_aggregate,
    risk_weights,
)

ALL_SPECS = [
    "expectation",
    "cvar_0.1",
    "cvar_0.5",
    "cvar_1",
    "wang_0.75",
    "wang_-0.5",
    "power_0.5",
    "power_2",
    "dual_power_2",
    "dual_power_0.5",
]


def test_expectation_and_cvar_exact_weights():
    np.testing.assert_allclose(parse_risk("expectation").weights(4), [0.25] * 4, rtol=0, atol=1e-15)
    np.testing.assert_allclose(parse_risk("cvar_0.5").weights(5), [0.4, 0.4, 0.2, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(parse_risk("cvar_0.1").weights(5), [1.0, 0, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(parse_risk("cvar_1").weights(3), [1 / 3] * 3, atol=1e-12)
    # alpha = 0.3 with n = 10: the 3 worst samples share the weight equally.
    np.testing.assert_allclose(parse_risk("cvar_0.3").weights(10), [1 / 3] * 3 + [0] * 7, atol=1e-12)


def test_wang_weights_match_the_ramu_reference():
    w = parse_risk("wang_0.75").weights(5)
    np.testing.assert_allclose(w, [0.464, 0.227, 0.152, 0.102, 0.056], atol=1e-3)
    # First weight from its definition Phi(Phi^-1(1/5) + 0.75) - 0.
    assert w[0] == pytest.approx(norm.cdf(norm.ppf(0.2) + 0.75), rel=1e-12)


def test_g_endpoints_and_values():
    for spec in ALL_SPECS:
        m = parse_risk(spec)
        assert m.g(0.0) == 0.0 and m.g(1.0) == 1.0, spec
    assert parse_risk("power_2").g(0.5) == pytest.approx(0.25)
    assert parse_risk("dual_power_2").g(0.5) == pytest.approx(0.75)
    assert parse_risk("cvar_0.25").g(0.1) == pytest.approx(0.4)
    with pytest.raises(ValueError, match="1.5"):
        parse_risk("expectation").g(1.5)


@pytest.mark.parametrize("spec", ALL_SPECS)
@pytest.mark.parametrize("n", [1, 2, 5, 17])
def test_weights_sum_to_one_and_coherent_are_non_increasing(spec, n):
    m = parse_risk(spec)
    w = m.weights(n)
    assert w.shape == (n,)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.all(w >= -1e-15)
    diffs = np.diff(w)
    if m.coherent:
        # A coherent measure never weights a better outcome more than a worse one.
        assert np.all(diffs <= 1e-12), (spec, w)
    elif n > 2:
        assert np.any(diffs > 1e-12), (spec, w)


def test_coherence_flags():
    coherent = {s: parse_risk(s).coherent for s in ALL_SPECS}
    assert coherent == {
        "expectation": True,
        "cvar_0.1": True,
        "cvar_0.5": True,
        "cvar_1": True,
        "wang_0.75": True,
        "wang_-0.5": False,
        "power_0.5": True,
        "power_2": False,
        "dual_power_2": True,
        "dual_power_0.5": False,
    }


def test_parse_aliases_case_and_instances():
    for alias in ("neutral", "mean", " Expectation ", "MEAN"):
        assert parse_risk(alias) == DistortionRiskMeasure("expectation")
    m = parse_risk("CVaR_0.25")
    assert m.kind == "cvar" and m.param == 0.25
    assert parse_risk(m) is m
    assert parse_risk("dual_power_3").kind == "dual_power"
    assert parse_risk("power_3").kind == "power"


@pytest.mark.parametrize("spec", ALL_SPECS + ["cvar_0.123456789", "wang_1e-3", "neutral"])
def test_spec_round_trip(spec):
    m = parse_risk(spec)
    assert parse_risk(m.spec) == m
    assert str(m) == m.spec
    np.testing.assert_array_equal(parse_risk(m.spec).weights(7), m.weights(7))
    assert parse_risk("cvar_0.10").spec == "cvar_0.1"
    assert parse_risk("dual_power_2.0").spec == "dual_power_2"


@pytest.mark.parametrize(
    "spec, fragment",
    [
        ("cvar", "'cvar'"),
        ("cvaR_", "'cvaR_'"),
        ("cvar_abc", "'abc'"),
        ("cvar_0", "alpha"),
        ("cvar_1.5", "alpha"),
        ("cvar_-0.1", "alpha"),
        ("cvar_nan", "finite"),
        ("wang_inf", "finite"),
        ("power_0", "> 0"),
        ("dual_power_-1", "> 0"),
        ("entropic_1", "'entropic_1'"),
        ("", "''"),
    ],
)
def test_bad_specs_raise_value_error_naming_spec_and_forms(spec, fragment):
    with pytest.raises(ValueError) as info:
        parse_risk(spec)
    message = str(info.value)
    assert fragment in message
    assert RISK_SPEC_FORMS in message


def test_bad_types_and_direct_construction():
    with pytest.raises(TypeError, match="0.5"):
        parse_risk(0.5)
    with pytest.raises(ValueError, match="alpha"):
        DistortionRiskMeasure("cvar", 2.0)
    with pytest.raises(ValueError, match="'foo'"):
        DistortionRiskMeasure("foo", 1.0)
    with pytest.raises(ValueError, match="no parameter"):
        DistortionRiskMeasure("expectation", 1.0)
    with pytest.raises(TypeError):
        DistortionRiskMeasure("cvar", "0.5")


@pytest.mark.parametrize("n", [0, -3, 2.5, True, "5"])
def test_bad_n(n):
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        parse_risk("cvar_0.5").weights(n)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        risk_weights(["expectation"], n)


def test_risk_weights_tensor():
    w = risk_weights(["cvar_0.5", "expectation", "wang_0.75"], 5, dtype=th.float64)
    assert w.shape == (3, 5) and w.dtype == th.float64
    np.testing.assert_allclose(w[0].numpy(), [0.4, 0.4, 0.2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(w[2].numpy(), parse_risk("wang_0.75").weights(5))
    with pytest.raises(ValueError, match="non-empty sequence"):
        risk_weights("cvar_0.5", 5)
    with pytest.raises(ValueError, match="non-empty sequence"):
        risk_weights([], 5)
    with pytest.raises(ValueError, match="'bogus'"):
        risk_weights(["expectation", "bogus"], 5)


def test_risk_aggregate_hand_computed_rewards_and_costs():
    # H = 2 heads (reward, cost), n = 3 samples, B = 2 transitions.
    samples = th.tensor(
        [
            [[3.0, 10.0], [1.0, 30.0], [2.0, 20.0]],  # reward head: samples per transition (column)
            [[0.5, 4.0], [0.1, 6.0], [0.9, 5.0]],  # cost head
        ]
    )
    weights = th.tensor([[0.5, 0.3, 0.2], [0.6, 0.4, 0.0]])
    out = risk_aggregate(samples, weights, th.tensor([False, True]))
    # Reward, worst (smallest) first: [1, 2, 3] and [10, 20, 30].
    r0 = 0.5 * 1 + 0.3 * 2 + 0.2 * 3
    r1 = 0.5 * 10 + 0.3 * 20 + 0.2 * 30
    # Cost, worst (largest) first: [0.9, 0.5, 0.1] and [6, 5, 4].
    c0 = 0.6 * 0.9 + 0.4 * 0.5 + 0.0 * 0.1
    c1 = 0.6 * 6 + 0.4 * 5 + 0.0 * 4
    expected = th.tensor([[r0, r1], [c0, c1]])
    th.testing.assert_close(out, expected)
    # Without flags both heads are treated as rewards (smallest cost first).
    out_all_rewards = risk_aggregate(samples, weights, None)
    th.testing.assert_close(out_all_rewards[1], th.tensor([0.6 * 0.1 + 0.4 * 0.5, 0.6 * 4 + 0.4 * 5]))
    th.testing.assert_close(risk_aggregate(samples, weights, [False, True]), expected)


def test_risk_aggregate_cvar_is_worst_mean_and_expectation_is_mean():
    gen = th.Generator().manual_seed(0)
    samples = th.randn(2, 10, 7, generator=gen, dtype=th.float64)
    w = risk_weights(["cvar_0.3", "cvar_0.3"], 10, dtype=th.float64)
    out = risk_aggregate(samples, w, th.tensor([False, True]))
    th.testing.assert_close(out[0], samples[0].sort(dim=0).values[:3].mean(0))
    th.testing.assert_close(out[1], samples[1].sort(dim=0, descending=True).values[:3].mean(0))
    w_mean = risk_weights(["mean", "mean"], 10, dtype=th.float64)
    th.testing.assert_close(risk_aggregate(samples, w_mean, th.tensor([True, False])), samples.mean(1))
    # Extra batch dimensions are allowed.
    out4 = risk_aggregate(samples.reshape(2, 10, 7, 1), w, th.tensor([False, True]))
    th.testing.assert_close(out4[..., 0], out)


def test_risk_aggregate_bad_shapes():
    samples = th.zeros(2, 5, 3)
    with pytest.raises(ValueError, match=r"\(2, 5\)"):
        risk_aggregate(samples, th.zeros(2, 4))
    with pytest.raises(ValueError, match="one per head"):
        risk_aggregate(samples, th.zeros(2, 5), th.tensor([True]))
    with pytest.raises(ValueError, match="one per head"):
        risk_aggregate(samples, th.zeros(2, 5), th.tensor([1, 0]))
    with pytest.raises(ValueError, match="shape"):
        risk_aggregate(th.zeros(5), th.zeros(5))
    assert math.isclose(float(risk_aggregate(th.ones(1, 1, 1), th.ones(1, 1))), 1.0)


def test_risk_aggregate_reads_no_values_back_to_host():
    # On the meta device any .item() / bool() (a host-device sync on CUDA) raises.
    meta = th.device("meta")
    out = risk_aggregate(
        th.empty(4, 5, 8, device=meta), th.empty(4, 5, device=meta), th.empty(4, dtype=th.bool, device=meta)
    )
    assert out.shape == (4, 8) and out.device == meta
