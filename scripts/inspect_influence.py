"""What a trained model's influence weights are made of (paper Eq. 9-11), along one episode.

Example::

    python scripts/inspect_influence.py --algo mpac --env CartpoleSwingup-RWRL \\
        --model logs/mpac/CartpoleSwingup-RWRL_1/CartpoleSwingup-RWRL.zip
    python scripts/inspect_influence.py ... --states-algo crpo --states-model path/to/crpo.zip

The states are those of one deterministic episode (at most ``-n`` steps, first reset with
``--seed``) of the model itself, or of ``--states-model`` (another policy, e.g. one that moves where
this one rests). At every state, ``component_influence`` of the model gives for each reward component
i the weight phi_i(s) its policy step uses, the action-gradient norm ||grad_a Q_i(s, a)|| that the
influence I_i(s) = phi_i(s) ||grad_a Q_i(s, a)|| is made of, and the head's value Q_i(s, a) (twin
minimum), at a = the model's mean action. Printed: one markdown row per component with their means
over the states (phi also its range) and the component's sum over the episode.

With ``--e-step`` a second table shows how the policy step sees those states: N actions drawn from
the target policy (as the E-step does), and for each reward head alone, for the composite of Eq. 11
(what ``e_step="composite"`` ranks) and for the per-component mixture (``e_step="per_component"``,
MO-MPO) the spread of the values over the actions and how far the E-step's weighted mean action lies
from the policy's mean (KL bound ``kl_epsilon``): how far that objective would move the policy. At a
rest where one head pays for not moving, the composite's shift is far below the other heads' own.
Two more rows: the cost head's own E-step (on ``-Q_c``, towards lower cost) and the model's own policy
step with its constraint as it stands (CRPO's switch with the cost estimate over these states, or the
Lagrange multiplier and, for the per-component mixture, the cost's share of the M-step target), so
the table shows whether the reward heads or the cost move the policy at those states.
``--mixture-bounds`` (repeatable) adds a mixture row for other per-component KL bounds at the same
states and actions, e.g. ``--mixture-bounds '{task: 1.0, "*": 0.001}'``: how far, and along which
head's direction, a policy step with those bounds would move the policy, without training it.

``--lambda-response`` (a per-component Lagrangian model, ``cost_e_step`` ``"penalty"`` or ``"hinge"``)
shows how the policy step answers the multiplier: for lambda on a grid (``--lambdas``), at the same
states and actions, the model's policy step with that lambda in place of its own, under both
``"penalty"`` and ``"hinge"``: the temperature solved (task head), how far the mean action moves, the
cosine of that move with the cost's own E-step (+1: all towards lower cost), and what the E-step's
weights buy on each head, ``E_q[Q_i] - E_pi[Q_i]`` (the cost head's negative: lower cost). Where the
reward heads' values hardly differ between actions (e.g. a swing-up at rest) a small lambda already
turns the penalty's whole step towards the cost; the hinge leaves actions within the budget alone.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

    from sb3_mpac.mpac import MPAC


def episode_states(policy: BaseAlgorithm, env_id: str, steps: int, seed: int) -> dict[str, Any]:
    """
    One deterministic episode of ``policy`` (at most ``steps``): ``run_episode``'s result with the
    ``states`` the policy acted on; ``vector_return`` holds the reward components' sums (empty when
    the env has none).
    """
    import gymnasium as gym

    from sb3_mpac.evaluation.perturbed import run_episode

    env = gym.make(env_id)
    try:
        return run_episode(policy, env, seed, max_steps=steps, record_states=True)
    finally:
        env.close()


def influence_table(model: MPAC, states: np.ndarray, sums: np.ndarray) -> str:
    """``model.component_influence`` over ``states`` as a markdown table, beside the episode ``sums``."""
    parts = model.component_influence(states)
    names = model.component_names
    lines = [
        "| component | phi mean [min, max] | mean ‖grad_a Q‖ | mean Q | episode sum |",
        "|---|---|---|---|---|",
    ]
    for i, name in enumerate(names):
        phi = parts["phi"][:, i]
        total = f"{sums[i]:.1f}" if len(sums) == len(names) else "-"
        lines.append(
            f"| {name} | {phi.mean():.3f} [{phi.min():.3f}, {phi.max():.3f}] | "
            f"{parts['grad_norm'][:, i].mean():.4f} | {parts['q'][:, i].mean():.1f} | {total} |"
        )
    return "\n".join(lines)


def sampled_values(model: MPAC, states: np.ndarray, n: int, seed: int) -> dict[str, Any]:
    """
    What the E-step sees at ``states``: ``n`` actions drawn from the target policy (seeded) and the
    critic's twin-reduced values of them, as a dict: ``obs_tensor``, ``obs`` (features), ``mean``,
    ``std`` ``(B, A)``, ``actions`` ``(N, B, A)``, ``q`` ``(m + 1, N, B)`` (the cost head last).
    """
    import torch as th

    gen = th.Generator(device=model.device).manual_seed(seed)
    with th.no_grad():
        obs_tensor = model.policy.obs_to_tensor(states)[0]
        obs = model.policy.obs_features(obs_tensor)
        mean, std = model.actor_target(obs)
        actions = mean + std * th.randn((n, *mean.shape), generator=gen, device=model.device)
        q = model.critic.heads(obs, model._critic_actions(actions).reshape(n * obs.shape[0], -1))
        q = model._twin_reduce(q).view(-1, n, obs.shape[0])
    return dict(obs_tensor=obs_tensor, obs=obs, mean=mean, std=std, actions=actions, q=q)


def shift(weights: Any, actions: Any, mean: Any) -> Any:
    """``(B, A)``: where E-step weights ``(N, B)`` over ``actions`` ``(N, B, A)`` move the mean, per state."""
    return (weights.unsqueeze(-1) * actions).sum(dim=0) - mean


def solve(model: MPAC, values: Any, epsilons: tuple[float, ...] | None = None) -> Any:
    """The temperatures of ``values`` ``(P, N, B)`` for ``epsilons`` (default the model's ``kl_epsilon``)."""
    import torch as th

    from sb3_mpac.common.mpo import solve_temperatures

    start = th.ones(values.shape[0], device=values.device)
    return solve_temperatures(values, epsilons or (model.kl_epsilon,) * values.shape[0], start)


def e_step_table(
    model: MPAC,
    states: np.ndarray,
    n_actions: int | None = None,
    seed: int = 0,
    mixture_bounds: Sequence[Any] = (),
) -> str:
    """
    Per reward head, the composite and the per-component mixture at ``states``: the mean spread (std)
    of the values over ``n_actions`` actions from the target policy (default the model's
    ``n_action_samples``) and the mean distance of the E-step's weighted mean action from the
    policy's mean, with the model's ``kl_epsilon``, as a markdown table.

    :param mixture_bounds: other per-component KL bounds (each as ``component_kl_epsilons`` takes them:
        a list or a dict, ``{"task": 0.1, "*": 0.001}``), one more mixture row each, at the same states
        and actions: how far the policy step would move the mean with those bounds
    """
    import torch as th

    from sb3_mpac.common.arguments import per_component
    from sb3_mpac.common.influence import composite_q
    from sb3_mpac.common.mpo import e_step_weights, mixture_e_step_weights

    n = n_actions or model.n_action_samples
    names = model.component_names
    m = len(names)
    drawn = sampled_values(model, states, n, seed)
    obs, mean, std, actions, q_all = (drawn[k] for k in ("obs", "mean", "std", "actions", "q"))
    q, q_cost = q_all[:m], q_all[m]
    phi = model._component_weights(obs)

    def moved(weights: th.Tensor) -> th.Tensor:
        return shift(weights, actions, mean)

    etas = solve(model, q)
    rows = [(name, q[i], moved(e_step_weights(q[i], etas[i]))) for i, name in enumerate(names)]
    composite = composite_q(q, phi)
    composite_weights = e_step_weights(composite, solve(model, composite[None])[0])
    rows.append(("composite (Eq. 11)", composite, moved(composite_weights)))
    # the mixture with the model's own per-component bounds (component_kl_epsilons) where it has them
    bounds, label, mixture_etas = tuple(model._component_epsilons), "per-component mixture", etas
    if bounds != (model.kl_epsilon,) * m:  # (otherwise the heads' temperatures above are the mixture's)
        label += " (KL bounds " + ", ".join(f"{b:g}" for b in bounds) + ")"
        mixture_etas = solve(model, q, bounds)
    rows.append((label, None, moved(mixture_e_step_weights(q, mixture_etas, phi))))
    for spec in mixture_bounds:
        other = per_component("--mixture-bounds", spec, names, model.kl_epsilon)
        label = "per-component mixture (KL bounds " + ", ".join(f"{b:g}" for b in other) + ")"
        rows.append((label, None, moved(mixture_e_step_weights(q, solve(model, q, other), phi))))
    cost_row = ("cost (-Q_c)", -q_cost, moved(e_step_weights(-q_cost, solve(model, -q_cost[None])[0])))
    rows.append(cost_row)
    step_label, step_weights = policy_step(model, q_all, phi, actions, drawn["obs_tensor"])
    rows.append((step_label, None, moved(step_weights)))
    head_shifts = [row[2] for row in rows[:m]] + [cost_row[2]]
    agree = " | ".join(f"cos with {name}" for name in [*names, "cost"])
    lines = [
        f"| objective | value spread over {n} actions | mean shift (KL {model.kl_epsilon:g}) | {agree} |",
        "|---|---|---|" + "---|" * (m + 1),
    ]
    for name, values, moved in rows:
        spread = "-" if values is None else f"{float(values.std(dim=0).mean()):.4f}"
        norm = float(th.linalg.vector_norm(moved, dim=-1).mean())
        cosines = [th.nn.functional.cosine_similarity(moved, other, dim=-1).mean() for other in head_shifts]
        cells = " | ".join(f"{float(c):+.2f}" for c in cosines)
        lines.append(f"| {name} | {spread} | {norm:.4f} | {cells} |")
    lines.append(
        f"\n(policy std {float(std.mean()):.3f}; means over {obs.shape[0]} states; cos: the mean cosine"
        " between"
        " that objective's shift and each head's own, state by state: +1 it moves the policy where the head"
        " would, -1 against it)"
    )
    return "\n".join(lines)


def policy_step(model: MPAC, q_all: Any, phi: Any, actions: Any, obs_tensor: Any) -> tuple[str, Any]:
    """
    The E-step weights the model's own policy step would use at these states, ``(N, B)``, and a label
    saying how the constraint enters: CRPO's switch with the cost estimate over these states (``Q_c(s,
    pi(s))``, as ``constraint_states="recent"`` takes it), or the Lagrange multiplier and the cost's share
    of the M-step target (``e_step="per_component"``, ``cost_e_step="mixture"``: ``lambda / (1 + lambda)``).
    """
    import torch as th

    from sb3_mpac.common.influence import composite_q
    from sb3_mpac.common.mpo import action_penalty, e_step_weights
    from sb3_mpac.common.safety import crpo_use_cost

    use_cost, multiplier, how = None, None, "unconstrained"
    with th.no_grad():
        if model.safety == "crpo":
            estimate = model._constraint_estimate(q_all[-1], obs_tensor)
            use_cost = crpo_use_cost(estimate, model.cost_budget)
            mode = "cost mode" if bool(use_cost) else "reward mode"
            how = f"CRPO: {mode}, estimate {float(estimate):.3g} vs budget {model.cost_budget:.3g}"
        elif model.safety == "lagrangian":
            multiplier = model.lagrange_multiplier()
            how = f"lambda {float(multiplier):.3g}"
            if model.e_step == "per_component" and model.cost_e_step == "mixture":
                how += f", the cost's share {float(multiplier / (1 + multiplier)):.2f}"
            elif model.e_step == "per_component":
                how += ", per-component penalty"
        if model.e_step == "per_component":
            penalty = action_penalty(actions, -1.0, 1.0)
            weights = model._per_component_weights(q_all, phi, penalty, use_cost, multiplier)
        else:
            objective = model._safe_objective(composite_q(q_all[:-1], phi), q_all[-1], use_cost, multiplier)
            weights = e_step_weights(objective, solve(model, objective[None])[0])
    return f"the model's policy step ({model.e_step}; {how})", weights


def check_lambda_model(model: MPAC) -> None:
    """A ValueError unless ``model`` steps by the per-component Lagrangian (what the lambda table probes)."""
    if model.e_step != "per_component" or model.safety != "lagrangian":
        raise ValueError(
            "--lambda-response probes the per-component Lagrangian's policy step: the model has "
            f"e_step={model.e_step!r}, safety={model.safety!r} (need 'per_component', 'lagrangian')"
        )


def lambda_response_table(
    model: MPAC, states: np.ndarray, lambdas: Sequence[float], n_actions: int | None = None, seed: int = 0
) -> str:
    """
    The per-component Lagrangian policy step at ``states`` for each multiplier in ``lambdas``, under
    ``cost_e_step="penalty"`` and ``"hinge"`` (the model's other settings as they are), as a markdown
    table: the mean temperature of the reward heads' E-steps, the mean distance of the E-step's weighted
    mean action from the policy's, its mean cosine with the cost's own E-step's move, and per head the
    change of the mean value ``E_q[Q_i] - E_pi[Q_i]`` over the sampled actions.
    """
    import torch as th

    from sb3_mpac.common.mpo import action_penalty, e_step_weights

    check_lambda_model(model)
    n = n_actions or model.n_action_samples
    drawn = sampled_values(model, states, n, seed)
    obs, mean, std, actions, q = (drawn[k] for k in ("obs", "mean", "std", "actions", "q"))
    with th.no_grad():
        phi = model._component_weights(obs)
        penalty = action_penalty(actions, -1.0, 1.0)
        cost_move = shift(e_step_weights(-q[-1], solve(model, -q[-1:])[0]), actions, mean)
    names = [*model.component_names, "cost"]
    saved_mode, saved_temperature = model.cost_e_step, model.temperature.clone()
    lines = [
        "| cost_e_step | lambda | temperature | mean shift | cos with the cost's step | "
        + " | ".join(f"dQ_{name}" for name in names)
        + " |",
        "|---|---|---|---|---|" + "---|" * len(names),
    ]
    try:
        for mode in ("penalty", "hinge"):
            model.cost_e_step = mode
            for lam in lambdas:
                model.temperature.copy_(saved_temperature)
                with th.no_grad():
                    weights = model._per_component_weights(q, phi, penalty, None, th.tensor(float(lam)))
                    moved = shift(weights, actions, mean)
                    gains = ((weights * q).sum(dim=1) - q.mean(dim=1)).mean(dim=1)  # (m + 1,)
                cos = th.nn.functional.cosine_similarity(moved, cost_move, dim=-1).mean()
                norm = th.linalg.vector_norm(moved, dim=-1).mean()
                eta = model.temperature[: len(names) - 1].mean()
                cells = " | ".join(f"{float(g):+.4f}" for g in gains)
                head = f"| {mode} | {lam:g} | {float(eta):.3g} | {float(norm):.4f} | {float(cos):+.2f}"
                lines.append(f"{head} | {cells} |")
    finally:
        model.cost_e_step = saved_mode
        model.temperature.copy_(saved_temperature)
    with th.no_grad():
        own = model.mean_action_cost(obs)  # what constraint_states="recent" averages
    spreads = ", ".join(f"{name} {float(q[i].std(dim=0).mean()):.4f}" for i, name in enumerate(names))
    over = float((q[-1] > model.cost_budget).float().mean())
    lines.append(
        f"\n(means over {obs.shape[0]} states, {n} actions each; policy std {float(std.mean()):.3f}; "
        f"value spread over the actions: {spreads}; Q_c(s, mean action) {float(own.mean()):.2f} against "
        f"the discounted budget {model.cost_budget:.3g}, {over:.0%} of the sampled actions over it; the "
        f"model's own lambda {float(model.lagrange_multiplier()):.3g})"
    )
    return "\n".join(lines)


def parse_bounds(text: str) -> Any:
    """``--mixture-bounds``' YAML (a list or a mapping), or a ValueError that names it."""
    import yaml

    try:
        spec = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ValueError(f"--mixture-bounds {text!r} is not YAML: {error}") from None
    if not isinstance(spec, list | dict):
        raise ValueError(
            f"--mixture-bounds {text!r} must be a list (one bound per component) or a mapping "
            "from component names (or '*') to bounds"
        )
    return spec


def load_model(algo: str, path: str, device: str) -> MPAC:
    """The model saved at ``path`` by the class behind the Zoo name ``algo``."""
    from sb3_mpac.zoo import algo_class

    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    return algo_class(algo).load(path, device=device)


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and print the table."""
    from sb3_mpac.common.arguments import per_component
    from sb3_mpac.zoo import ZOO_ALGO_NAMES

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", required=True, choices=ZOO_ALGO_NAMES, help="algo of the model probed")
    parser.add_argument("--model", required=True, help="its saved zip")
    parser.add_argument("--env", required=True, help="environment id, e.g. CartpoleSwingup-RWRL")
    parser.add_argument("--states-algo", choices=ZOO_ALGO_NAMES, help="algo of --states-model")
    parser.add_argument("--states-model", help="a zip whose episode gives the states (default --model)")
    parser.add_argument("-n", "--n-timesteps", type=int, default=1000, help="steps at most (default 1000)")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the reset (default 1000)")
    parser.add_argument("--device", default="cpu", help="PyTorch device (default cpu)")
    parser.add_argument("--e-step", action="store_true", help="also the E-step table (see above)")
    parser.add_argument(
        "--mixture-bounds",
        action="append",
        default=[],
        metavar="YAML",
        help="with --e-step, one more mixture row with these per-component KL bounds, as "
        "component_kl_epsilons takes them ('{task: 0.1, \"*\": 0.001}' or '[0.01, 0.01, 0.1]'); repeatable",
    )
    parser.add_argument(
        "--lambda-response", action="store_true", help="also the policy step's answer to the multiplier"
    )
    parser.add_argument(
        "--lambdas",
        type=float,
        nargs="+",
        default=[0.0, 0.05, 0.1, 0.3, 1.0, 3.0],
        help="with --lambda-response, the multipliers (default 0 0.05 0.1 0.3 1 3)",
    )
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)

    import gymnasium as gym

    import sb3_mpac  # noqa: F401  (registers the envs)

    try:
        if args.n_timesteps < 1:
            raise ValueError(f"-n must be a positive number of steps, got {args.n_timesteps}")
        if (args.states_model is None) != (args.states_algo is None):
            raise ValueError("--states-model and --states-algo go together (the class that saved the zip)")
        model = load_model(args.algo, args.model, args.device)
        acting = model
        if args.states_model is not None:
            acting = load_model(args.states_algo, args.states_model, args.device)
        probe = gym.make(args.env)
        env_space = probe.observation_space
        probe.close()
        for name, loaded in (("--model", model), ("--states-model", acting)):
            if loaded.observation_space != env_space:
                raise ValueError(
                    f"{name} observes {loaded.observation_space}, {args.env} gives {env_space}: "
                    "was it trained on another env?"
                )
        bounds = [parse_bounds(text) for text in args.mixture_bounds]
        if bounds and not args.e_step:
            raise ValueError("--mixture-bounds adds rows to the E-step table: give --e-step too")
        if any(not np.isfinite(lam) or lam < 0 for lam in args.lambdas):
            raise ValueError(f"--lambdas must be finite numbers >= 0, got {args.lambdas}")
        if args.lambda_response:
            check_lambda_model(model)
        for spec in bounds:  # checked against the model's components before the episode runs
            per_component("--mixture-bounds", spec, model.component_names, model.kl_epsilon)
        episode = episode_states(acting, args.env, args.n_timesteps, args.seed)
    except (ValueError, FileNotFoundError, gym.error.Error) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    whose = "its own" if args.states_model is None else f"{args.states_algo} {args.states_model}'s"
    print(
        f"{args.algo} {args.model} at {whose} {len(episode['states'])} states on {args.env} "
        f"(episode return {episode['return']:.1f}, cost {episode['cost']:.0f}):\n"
    )
    print(influence_table(model, episode["states"], episode["vector_return"]))
    if args.e_step:
        print()
        print(e_step_table(model, episode["states"], mixture_bounds=bounds))
    if args.lambda_response:
        print()
        print(lambda_response_table(model, episode["states"], args.lambdas))
    return 0


if __name__ == "__main__":
    sys.exit(main())
