"""
The rest trap of the composite E-step, in isolation, and the options that address it.

At the cartpole's rest (pole hanging, cart centred) the ``smooth_centered`` component pays most for
not moving (its value falls with any push: concave around the mean action) while the upright
components gain only a little from a push in the direction that starts a swing. One E-step on the
composite ``sum_i phi_i Q_i`` ranks the sampled actions by the sum, whose maximum is then almost at the
current mean: the concave component vetoes the others. MO-MPO's per-component E-steps
(``e_step="per_component"``) give each component its own KL-bounded improvement and mix them, so
the two improving components move the policy whatever the curvature of the third.
"""

import pytest
import torch as th

from sb3_mpac import MPO
from sb3_mpac.common.influence import composite_q, influence_weights
from sb3_mpac.common.mpo import e_step_weights, mixture_e_step_weights, solve_temperatures


def _rest_heads(n: int = 4096, seed: int = 0) -> tuple[th.Tensor, th.Tensor]:
    """N actions around the mean 0 (std 0.3, as the policy's), and three heads' values of them."""
    gen = th.Generator().manual_seed(seed)
    actions = 0.3 * th.randn(n, 1, generator=gen, dtype=th.float64)  # (N, B=1)
    upright = 0.05 * actions  # a small gain for pushing one way
    task = 0.05 * actions
    still = -10.0 * actions**2  # the largest value at the mean, falling with any push
    return actions, th.stack([upright, still, task])  # (3, N, 1)


def _weighted_mean(actions: th.Tensor, weights: th.Tensor) -> float:
    return float((weights * actions).sum(dim=0).item())


def test_composite_e_step_stays_at_the_rest_per_component_moves():
    actions, q = _rest_heads()
    phi = th.full((3, 1), 1.0 / 3.0, dtype=th.float64)
    eps = 0.1
    composite = composite_q(q, phi)  # (N, 1)
    eta = solve_temperatures(composite.unsqueeze(0), (eps,), th.ones(1, dtype=th.float64))
    shift_composite = _weighted_mean(actions, e_step_weights(composite, eta[0]))
    etas = solve_temperatures(q, (eps,) * 3, th.ones(3, dtype=th.float64))
    shift_per_component = _weighted_mean(actions, mixture_e_step_weights(q, etas, phi))
    # The composite's optimum is at 0.1 / (2 * 10) = 0.005: the E-step goes there and no further
    assert abs(shift_composite) < 0.01
    # Each improving head moves its distribution by a full KL step (about 0.13 for std 0.3, KL 0.1);
    # the mixture keeps two thirds of that
    assert shift_per_component > 0.06
    assert shift_per_component > 10 * abs(shift_composite)


def test_mixture_weights_are_distributions_and_one_objective_is_the_plain_e_step():
    _, q = _rest_heads(n=64)
    q = q.expand(3, 64, 5).clone() + th.randn(3, 64, 5, dtype=th.float64)
    mix = th.softmax(th.randn(3, 5, dtype=th.float64), dim=0)
    eta = th.tensor([0.5, 1.0, 2.0], dtype=th.float64)
    weights = mixture_e_step_weights(q, eta, mix)
    assert weights.shape == (64, 5)
    assert th.allclose(weights.sum(dim=0), th.ones(5, dtype=th.float64))
    assert bool((weights >= 0).all())
    single = mixture_e_step_weights(q[:1], eta[:1], th.ones(1, 5, dtype=th.float64))
    assert th.allclose(single, e_step_weights(q[0], eta[0]))


def test_normalized_influence_is_scale_free_and_favours_the_steeper_head():
    grads = th.tensor([[[0.024]], [[0.0027]], [[0.025]]])  # the rest state's gradient norms, measured
    raw = influence_weights(grads, tau=0.1)
    normalized = influence_weights(grads, tau=0.1, normalize=True)
    assert float((raw - 1.0 / 3.0).abs().max()) < 0.02  # so small: near uniform (0.34, 0.32, 0.34 measured)
    assert float(normalized[1, 0]) < 0.05  # the flat head gets almost nothing
    assert th.allclose(influence_weights(100.0 * grads, tau=0.1, normalize=True), normalized)
    zero = influence_weights(th.zeros(3, 2, 1), tau=0.1, normalize=True)
    assert th.allclose(zero, th.full((3, 2), 1.0 / 3.0))


def _short_mpo(e_step: str) -> MPO:
    model = MPO(
        "MlpPolicy",
        "SafePointMass-v0",
        learning_starts=100,
        train_freq=50,
        gradient_steps=10,
        batch_size=32,
        n_action_samples=8,
        policy_kwargs={"net_arch": [16, 16]},
        e_step=e_step,
        seed=3,
        device="cpu",
    )
    model.learn(300)
    return model


def test_per_component_with_one_component_is_mpo():
    """With the scalar reward as the only component MO-MPO's E-step is MPO's: the same updates."""
    a, b = _short_mpo("composite"), _short_mpo("per_component")
    for p, q in zip(a.actor.parameters(), b.actor.parameters(), strict=True):
        assert th.allclose(p, q, atol=1e-5)
    assert th.allclose(a.temperature, b.temperature[0], rtol=1e-4)


def test_the_cartpole_decomposition_prefers_the_rest_to_exploring_around_it():
    """scripts/rest_landscape.py: the env's own returns, no learning. Noise around the rest lowers the
    equally weighted composite and raises the task reward: the trap is in the objective."""
    from script_loader import load_script

    rows = load_script("rest_landscape").landscape("CartpoleSwingup-RWRL", [0.0, 0.5], 2, 300, 0.99, 1000)
    rest, noisy = rows
    task = rest["names"].index("task")
    assert rest["composite"] > noisy["composite"] + 0.5
    assert noisy["components"][task] > rest["components"][task]
    assert rest["cost"] == 0


def _two_component_mpac(**kwargs):
    from sb3_mpac import MPAC
    from sb3_mpac.envs.toy import RestTrapEnv

    settings = dict(policy_kwargs=dict(net_arch=[8]), e_step="per_component", seed=0, device="cpu")
    return MPAC("MlpPolicy", RestTrapEnv(), **{**settings, **kwargs})


def test_component_kl_epsilons_state_a_preference():
    """MO-MPO's preferences: of two heads that pull the policy opposite ways with equal weight, the one
    with the larger KL bound wins the mixture; equal bounds cancel."""
    gen = th.Generator().manual_seed(0)
    actions = 0.3 * th.randn(512, 8, 1, generator=gen)  # (N, B, A)
    a = actions[..., 0]
    q = th.stack([a, -a, th.zeros_like(a)])  # heads task (up with a), still (down with a), cost 0
    phi, penalty = th.full((2, 8), 0.5), th.zeros_like(a)
    shifts = {}
    for epsilons in ([0.1, 0.001], [0.001, 0.1], [0.05, 0.05], {"still": 0.001}):
        model = _two_component_mpac(component_kl_epsilons=epsilons)
        weights = model._per_component_weights(q, phi, penalty, None, None)
        key = tuple(epsilons) if isinstance(epsilons, list) else "dict"
        shifts[key] = float((weights * a).sum(dim=0).mean())
    assert shifts[(0.1, 0.001)] > 0.05
    assert shifts[(0.001, 0.1)] < -0.05
    assert abs(shifts[(0.05, 0.05)]) < 0.01
    # a dict names the components it changes; the others keep kl_epsilon (0.1): as [0.1, 0.001]
    assert shifts["dict"] == shifts[(0.1, 0.001)]


def test_per_component_star_entry_sets_every_component_not_named():
    """``{"task": 0.1, "*": 0.01}`` gives the task 0.1 and every other component 0.01, whatever the
    other components are called (the cartpole's and the walker's differ); without ``"*"`` the others
    keep the default."""
    from sb3_mpac.common.arguments import per_component

    spec = {"task": 0.1, "*": 0.01}
    cartpole = ("upright_control", "smooth_centered", "task")
    walker = ("task", "upright", "stand")
    assert per_component("eps", spec, cartpole, 0.5) == (0.01, 0.01, 0.1)
    assert per_component("eps", spec, walker, 0.5) == (0.1, 0.01, 0.01)
    assert per_component("eps", {"task": 0.1}, walker, 0.5) == (0.1, 0.5, 0.5)
    assert per_component("eps", {"*": 0.2}, walker, 0.5) == (0.2, 0.2, 0.2)


def test_component_kl_epsilons_bad_input_is_refused():
    import pytest

    from sb3_mpac.common.arguments import HyperparameterError

    with pytest.raises(HyperparameterError, match="has 3 entries, but there are 2 reward components"):
        _two_component_mpac(component_kl_epsilons=[0.1, 0.1, 0.1])
    with pytest.raises(HyperparameterError, match=r"kl_epsilons\['still'\] must be a finite number > 0"):
        _two_component_mpac(component_kl_epsilons=[0.1, -1.0])
    with pytest.raises(HyperparameterError, match=r"names \['stil'\], which are not reward comp"):
        _two_component_mpac(component_kl_epsilons={"stil": 0.01})
    with pytest.raises(HyperparameterError, match="must be a list .* or a dict"):
        _two_component_mpac(component_kl_epsilons=0.01)
    with pytest.raises(HyperparameterError, match=r"kl_epsilons\['still'\] must be a finite number > 0"):
        _two_component_mpac(component_kl_epsilons={"task": 0.1, "*": 0.0})
    with pytest.raises(HyperparameterError, match="needs e_step='per_component'"):
        _two_component_mpac(component_kl_epsilons=[0.1, 0.1], e_step="composite")


def test_cost_e_step_penalty_scales_with_the_cost_mixture_does_not():
    """Under the Lagrangian, ``cost_e_step="mixture"`` gives the cost's own KL-bounded E-step the weight
    lambda / (1 + lambda) however little the cost-Q differs between actions; ``"penalty"`` ranks each
    component's actions by Q_i - lambda Q_c, so a tiny cost barely moves the policy and a large one
    reverses it."""
    gen = th.Generator().manual_seed(0)
    a = 0.3 * th.randn(512, 8, generator=gen)  # (N, B): one action dimension
    phi, penalty, multiplier = th.full((2, 8), 0.5), th.zeros_like(a), th.tensor(1.0)
    shifts = {}
    for mode in ("mixture", "penalty"):
        model = _two_component_mpac(safety="lagrangian", cost_e_step=mode)
        for scale in (1e-4, 10.0):
            q = th.stack([a, a, scale * a])  # both rewards and the cost rise with the action
            weights = model._per_component_weights(q, phi, penalty, None, multiplier)
            assert th.allclose(weights.sum(dim=0), th.ones(8))
            shifts[mode, scale] = float((weights * a).sum(dim=0).mean())
        free = model._per_component_weights(q, phi, penalty, None, None)  # unconstrained
        shifts[mode, "free"] = float((free * a).sum(dim=0).mean())
    # mixture: lambda = 1 halves the rewards' step and adds the cost's full step the other way, at any scale
    assert abs(shifts["mixture", 1e-4]) < 0.01 and abs(shifts["mixture", 10.0]) < 0.01
    # penalty: a tiny cost leaves the rewards' step; a cost 10x the rewards turns it around
    assert shifts["penalty", 1e-4] > 0.9 * shifts["penalty", "free"] > 0.05
    assert shifts["penalty", 10.0] < -0.05


def test_cost_e_step_hinge_charges_only_actions_over_the_budget():
    """``cost_e_step="hinge"`` ranks by Q_i - lambda max(0, Q_c - B): where every sampled action's cost
    value is within the budget B the policy step is the unconstrained one whatever lambda (the rest
    trap of ``"penalty"``, whose large lambda turns any step towards lower cost); where every one is over
    it, ``"penalty"``'s step (a constant per state changes no ranking); across B, in between."""
    gen = th.Generator().manual_seed(0)
    a = 0.3 * th.randn(512, 8, generator=gen)  # (N, B): one action dimension
    phi, penalty, multiplier = th.full((2, 8), 0.5), th.zeros_like(a), th.tensor(5.0)
    models = {m: _two_component_mpac(safety="lagrangian", cost_e_step=m) for m in ("penalty", "hinge")}
    budget = models["hinge"].cost_budget
    assert budget > 5.0

    def shift(mode: str, cost: th.Tensor | None, lam: th.Tensor | None = multiplier) -> float:
        q = th.stack([a, a, th.zeros_like(a) if cost is None else cost])  # both rewards rise with a
        weights = models[mode]._per_component_weights(q, phi, penalty, None, lam)
        assert th.allclose(weights.sum(dim=0), th.ones(8))
        return float((weights * a).sum(dim=0).mean())

    free = shift("hinge", None, None)
    assert free > 0.05
    within, above, across = budget - 5.0 + a, budget + 50.0 + a, budget + 10.0 * a  # cost rises with a
    assert shift("hinge", within) == pytest.approx(free, abs=1e-6)
    assert shift("penalty", within) < -0.05  # lambda 5 reverses the rewards' step
    assert shift("hinge", above) == pytest.approx(shift("penalty", above), abs=1e-6)
    assert shift("penalty", across) < shift("hinge", across) < free
    stats = models["hinge"]._make_stat_names()
    assert "cost_over_budget_fraction" in stats
    assert "cost_over_budget_fraction" not in models["penalty"]._make_stat_names()


def test_cost_e_step_bad_input_is_refused():
    import pytest

    from sb3_mpac.common.arguments import HyperparameterError

    with pytest.raises(HyperparameterError, match="cost_e_step"):
        _two_component_mpac(safety="lagrangian", cost_e_step="scaled")
    with pytest.raises(HyperparameterError, match="needs e_step='per_component' and safety='lagrangian'"):
        _two_component_mpac(safety="crpo", cost_e_step="penalty")
    with pytest.raises(HyperparameterError, match="cost_e_step='hinge' needs e_step='per_component'"):
        _two_component_mpac(safety=None, cost_e_step="hinge")
    with pytest.raises(HyperparameterError, match="needs e_step='per_component' and safety='lagrangian'"):
        _two_component_mpac(safety="lagrangian", cost_e_step="penalty", e_step="composite")
