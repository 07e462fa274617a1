"""Tests of the next-state uncertainty model (sb3_mpac.common.uncertainty)."""

import pytest
import torch as th

from sb3_mpac.common.uncertainty import check_epsilon, perturb_next_states


def _bounds(obs, next_obs, eps):
    lo = obs + (next_obs - obs) * (1 - eps)
    hi = obs + (next_obs - obs) * (1 + eps)
    return th.minimum(lo, hi), th.maximum(lo, hi)


@pytest.mark.parametrize("eps", [0.1, 0.5, th.tensor([0.0, 0.1, 0.3, 1.0])])
def test_perturbed_states_stay_in_uncertainty_set(eps):
    th.manual_seed(0)
    obs = th.randn(64, 4, dtype=th.float64)
    next_obs = obs + th.randn(64, 4, dtype=th.float64)
    eps_t = th.as_tensor(eps, dtype=th.float64)
    out = perturb_next_states(obs, next_obs, 5, eps_t if isinstance(eps, th.Tensor) else eps)
    assert out.shape == (5, 64, 4) and out.dtype == th.float64
    lo, hi = _bounds(obs, next_obs, eps_t)
    assert th.all(out >= lo - 1e-12) and th.all(out <= hi + 1e-12)
    # The implied x = (s~ - s) / (s' - s) - 1 fills [-eps, eps] (not collapsed onto s').
    x = (out - obs) / (next_obs - obs) - 1
    spread = x.amax(dim=(0, 1)) - x.amin(dim=(0, 1))
    th.testing.assert_close(spread, 2 * eps_t.expand(4), atol=0.1 * float(eps_t.max()) + 1e-9, rtol=0)
    # Samples differ across the n draws unless eps is zero in that dimension.
    varies = (out.std(dim=0) > 0).all(dim=0)
    th.testing.assert_close(varies, eps_t.expand(4) > 0)


def test_zero_epsilon_returns_next_state_and_generator_reproducible():
    obs, next_obs = th.randn(3, 2), th.randn(3, 2)
    out = perturb_next_states(obs, next_obs, 4, 0.0)
    th.testing.assert_close(out, next_obs.expand(4, 3, 2))
    a = perturb_next_states(obs, next_obs, 4, 0.2, generator=th.Generator().manual_seed(3))
    b = perturb_next_states(obs, next_obs, 4, 0.2, generator=th.Generator().manual_seed(3))
    th.testing.assert_close(a, b)
    th.manual_seed(7)
    c = perturb_next_states(obs, next_obs, 4, 0.2)
    th.manual_seed(7)
    th.testing.assert_close(perturb_next_states(obs, next_obs, 4, 0.2), c)
    # The inputs are not modified in place.
    assert not th.equal(a, next_obs.expand(4, 3, 2))


def test_uniform_distribution_of_x():
    th.manual_seed(1)
    obs, next_obs = th.zeros(20000, 1), th.ones(20000, 1)
    x = perturb_next_states(obs, next_obs, 1, 0.1)[0, :, 0] - 1.0
    assert abs(float(x.mean())) < 3e-3
    assert float(x.var()) == pytest.approx(0.1**2 / 3, rel=0.05)


@pytest.mark.parametrize("n", [0, -1, 2.0, True])
def test_bad_n(n):
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        perturb_next_states(th.zeros(2, 3), th.zeros(2, 3), n, 0.1)


@pytest.mark.parametrize(
    "eps, err, fragment",
    [
        (-0.1, ValueError, "-0.1"),
        (float("nan"), ValueError, "nan"),
        (float("inf"), ValueError, "inf"),
        ("0.1", TypeError, "'0.1'"),
        (True, TypeError, "True"),
        (th.tensor([0.1, -0.2, 0.1]), ValueError, ">= 0"),
        (th.tensor([0.1, float("nan"), 0.1]), ValueError, "finite"),
        (th.tensor([0.1, 0.1]), ValueError, r"\(3,\)"),
        (th.tensor([1, 1, 1]), TypeError, "floating point"),
    ],
)
def test_bad_epsilon(eps, err, fragment):
    with pytest.raises(err, match=fragment):
        perturb_next_states(th.zeros(2, 3), th.zeros(2, 3), 5, eps)
    with pytest.raises(err, match=fragment):
        check_epsilon(eps, 3)


def test_bad_shapes():
    with pytest.raises(ValueError, match="same shape"):
        perturb_next_states(th.zeros(2, 3), th.zeros(2, 4), 5, 0.1)


def test_reads_no_values_back_to_host():
    # On the meta device any .item() / bool() (a host-device sync on CUDA) raises.
    meta = th.device("meta")
    obs = th.empty(8, 3, device=meta)
    assert perturb_next_states(obs, obs, 5, 0.1).shape == (5, 8, 3)
    assert perturb_next_states(obs, obs, 5, th.empty(3, device=meta)).shape == (5, 8, 3)
    with pytest.raises(ValueError, match=r"\(3,\)"):
        perturb_next_states(obs, obs, 5, th.empty(2, device=meta))


def test_pre_drawn_uniform_gives_the_same_states_as_drawing_and_is_not_modified():
    obs, next_obs = th.randn(6, 3), th.randn(6, 3)
    th.manual_seed(11)
    drawn = perturb_next_states(obs, next_obs, 4, 0.3)
    th.manual_seed(11)
    uniform = th.rand(4, 6, 3)
    kept = uniform.clone()
    th.testing.assert_close(perturb_next_states(obs, next_obs, 4, 0.3, uniform=uniform), drawn)
    assert th.equal(uniform, kept)
    # u = 0 and u -> 1 are the ends of the uncertainty set s + (s' - s)(1 -+ eps)
    ends = perturb_next_states(obs, next_obs, 2, 0.3, uniform=th.stack([th.zeros(6, 3), th.ones(6, 3)]))
    th.testing.assert_close(ends[0], obs + (next_obs - obs) * 0.7)
    th.testing.assert_close(ends[1], obs + (next_obs - obs) * 1.3)


def test_bad_pre_drawn_uniform():
    obs = th.zeros(6, 3)
    with pytest.raises(ValueError, match=r"uniform must have shape \(4, 6, 3\).*got \(4, 6\)"):
        perturb_next_states(obs, obs, 4, 0.1, uniform=th.rand(4, 6))
    with pytest.raises(ValueError, match="either generator or uniform"):
        perturb_next_states(obs, obs, 4, 0.1, generator=th.Generator(), uniform=th.rand(4, 6, 3))
