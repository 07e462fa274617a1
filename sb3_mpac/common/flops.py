"""Analytic matmul FLOP count of one MPAC gradient update (for the benchmark's hardware bound).

Counts what ``torch.utils.flop_counter.FlopCounterMode`` counts: ``2 * M * K * N`` per matrix
product (``mm``, ``addmm``, ``bmm``, ``baddbmm``), forward and backward; element-wise work (layer
norm, activations, Adam, the temperature solve) is not counted. The backward of a product
``Y = X W`` costs ``2 M K N`` for ``dW`` and the same again for ``dX`` when ``X`` needs a gradient.

The count follows the data path of ``MPAC._update`` (Algorithm 1):

1. risk-aware targets (no grad): target actor and target critic ensemble (all ``E = H * n_critics``
   members) at the ``n * B`` perturbed next states (``B`` when not robust);
2. critic step: online ensemble at ``B`` pairs, forward and backward (no gradient w.r.t. the data);
3. influence weights (``weighting="influence"`` with ``m > 1``): online actor mean at ``B`` states
   (no grad), the ``m * n_critics`` reward members at ``B`` pairs, backward to the actions only;
4. E-step: target actor at ``B`` states, target ensemble at ``N * B`` pairs (observation part of the
   first layer computed once per state) and the composite Q (Eq. 11);
5. M-step: online actor forward and backward at ``B`` states.
"""

from __future__ import annotations

from collections.abc import Sequence


def _check_widths(widths: Sequence[int], name: str) -> list[int]:
    widths = list(widths)
    if not widths or not all(isinstance(w, int) and not isinstance(w, bool) and w > 0 for w in widths):
        raise ValueError(f"{name} must be a non-empty list of positive integers, got {widths!r}")
    return widths


def _check_count(name: str, value: int, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


def actor_flops(
    rows: int, obs_dim: int, action_dim: int, widths: Sequence[int], backward: bool = False
) -> int:
    """
    Matmul FLOPs of the Gaussian actor (mean and std from one ``2 A`` output layer) at ``rows`` states.

    :param rows: number of states
    :param obs_dim: observation size d
    :param action_dim: action size A
    :param widths: hidden widths
    :param backward: add the backward pass (weight gradients everywhere, input gradients for every
        layer but the first, whose input is data)
    :return: FLOP count
    """
    dims = [obs_dim, *widths, 2 * action_dim]
    forward = sum(2 * rows * d_in * d_out for d_in, d_out in zip(dims[:-1], dims[1:], strict=False))
    if not backward:
        return forward
    first = 2 * rows * dims[0] * dims[1]
    return forward + forward + (forward - first)


def critic_flops(
    obs_rows: int,
    action_rows: int,
    members: int,
    obs_dim: int,
    action_dim: int,
    widths: Sequence[int],
    backward: str | None = None,
) -> int:
    """
    Matmul FLOPs of ``members`` critic ensemble members: the first layer split into an observation
    part at ``obs_rows`` states and an action part at ``action_rows`` rows (``action_rows`` is a
    multiple of ``obs_rows``: K actions per state), then the hidden layers and the scalar output at
    ``action_rows`` rows.

    :param obs_rows: states B
    :param action_rows: state-action pairs K * B
    :param members: ensemble members evaluated
    :param obs_dim: observation size d
    :param action_dim: action size A
    :param widths: hidden widths
    :param backward: ``None`` (forward only), ``"params"`` (gradients of all weights, none w.r.t. the
        data) or ``"actions"`` (gradient w.r.t. the actions only, no weight gradients)
    :return: FLOP count
    """
    if backward not in (None, "params", "actions"):
        raise ValueError(f"backward must be None, 'params' or 'actions', got {backward!r}")
    dims = [*widths, 1]
    first_obs = 2 * obs_rows * obs_dim * widths[0] * members
    first_act = 2 * action_rows * action_dim * widths[0] * members
    pairs = zip(dims[:-1], dims[1:], strict=False)
    deep = sum(2 * action_rows * d_in * d_out * members for d_in, d_out in pairs)
    forward = first_obs + first_act + deep
    if backward is None:
        return forward
    if backward == "params":
        return forward + first_obs + first_act + 2 * deep  # dW everywhere, dX above the first layer
    return forward + deep + first_act  # dX through the deep layers and into the action block


def mpac_update_flops(
    obs_dim: int,
    action_dim: int,
    n_reward_heads: int,
    n_critics: int = 2,
    critic_widths: Sequence[int] = (256, 256, 256),
    actor_widths: Sequence[int] = (256, 256, 256),
    batch_size: int = 256,
    n_perturbations: int = 5,
    n_action_samples: int = 20,
    robust: bool = True,
    influence: bool = True,
) -> dict[str, int]:
    """
    Matmul FLOPs of one MPAC update, per phase and in total.

    :param obs_dim: observation size d
    :param action_dim: action size A
    :param n_reward_heads: reward components m (the cost head is added: H = m + 1)
    :param n_critics: twins per head
    :param critic_widths: critic hidden widths
    :param actor_widths: actor hidden widths
    :param batch_size: batch B
    :param n_perturbations: perturbed next states n (used when ``robust``)
    :param n_action_samples: E-step actions N per state
    :param robust: risk-aware targets over perturbed next states
    :param influence: influence weights (Eq. 9-10); False for fixed weights
    :return: dict with the keys ``targets``, ``critic_step``, ``influence``, ``e_step``, ``m_step``
        and ``total``
    """
    for name, value in (
        ("obs_dim", obs_dim),
        ("action_dim", action_dim),
        ("n_reward_heads", n_reward_heads),
        ("n_critics", n_critics),
        ("batch_size", batch_size),
        ("n_perturbations", n_perturbations),
        ("n_action_samples", n_action_samples),
    ):
        _check_count(name, value)
    critic_widths = _check_widths(critic_widths, "critic_widths")
    actor_widths = _check_widths(actor_widths, "actor_widths")
    d, a, b = obs_dim, action_dim, batch_size
    members = (n_reward_heads + 1) * n_critics
    rows = n_perturbations * b if robust else b
    phases = {
        "targets": actor_flops(rows, d, a, actor_widths)
        + critic_flops(rows, rows, members, d, a, critic_widths),
        "critic_step": critic_flops(b, b, members, d, a, critic_widths, backward="params"),
        "influence": 0,
        # + the composite Q of Eq. 11, an (m, N, B) x (m, B) contraction that einsum runs as a bmm
        # (for m = 1 it is an element-wise product, no matmul)
        "e_step": actor_flops(b, d, a, actor_widths)
        + critic_flops(b, n_action_samples * b, members, d, a, critic_widths)
        + (2 * n_reward_heads * n_action_samples * b if n_reward_heads > 1 else 0),
        "m_step": actor_flops(b, d, a, actor_widths, backward=True),
    }
    if influence and n_reward_heads > 1:
        reward_members = n_reward_heads * n_critics
        phases["influence"] = actor_flops(b, d, a, actor_widths) + critic_flops(
            b, b, reward_members, d, a, critic_widths, backward="actions"
        )
    phases["total"] = sum(phases.values())
    return phases
