"""One optimized MPAC update equals a plain reference computation of the same update.

The reference below is written for clarity, not speed: loops over heads, twins, samples and states,
per-member ``F.linear`` math read from the ensemble's stacked weights, explicit sorting with the risk
weights ``g(i/n) - g((i-1)/n)``, one autograd call per head for the influences (Eq. 9-10), the
E-step temperatures from ``scipy.optimize.minimize_scalar`` and the optimizers re-implemented by hand.
Both sides see the same batch (the replay sample is drawn once and replayed) and the same torch
random numbers (the global RNG is re-seeded before each side, which draws in the order of
Algorithm 1: perturbations ``U(n, B, d)``, target-actor noise ``N(K, B, A)`` (shared by the n perturbed
copies), E-step noise ``N(N, B, A)``). The critics' output scales (``normalize_values``) are set before
the reference copies the model, so that both sides start from the same scaled critics.

Actor and critic use plain SGD in most cases: an Adam step is nearly ``lr * sign(grad)`` at the first
update and would hide a wrongly scaled gradient; one Adam case checks the optimizer state path.
"""

import copy
import math
import traceback

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
from scipy.optimize import minimize_scalar
from stable_baselines3.common.logger import configure
from toolchain import needs_cpu_toolchain
from torch.utils._python_dispatch import TorchDispatchMode

from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC
from sb3_mpac.mpac.presets import CRPO

BATCH, N_ACTIONS, N_PERT, ARCH = 16, 4, 3, [8, 8]


# ------------------------------------------------------------------------------------ reference


def g_risk(spec: str, u: float) -> float:
    """Distortion function of the specs used here (written out, not imported)."""
    if spec == "expectation":
        return u
    if spec.startswith("cvar_"):
        return min(u / float(spec[5:]), 1.0)
    raise NotImplementedError(spec)


def actor_forward(p: dict, obs: th.Tensor, n_layers: int) -> tuple[th.Tensor, th.Tensor]:
    h = F.linear(obs, p["latent.0.weight"], p["latent.0.bias"])
    h = th.tanh(F.layer_norm(h, h.shape[-1:], p["latent.1.weight"], p["latent.1.bias"]))
    for k in range(1, n_layers):
        index = 3 + 2 * (k - 1)  # latent = [Linear, LayerNorm, Tanh, (Linear, ELU), ...]
        h = F.elu(F.linear(h, p[f"latent.{index}.weight"], p[f"latent.{index}.bias"]))
    out = F.linear(h, p["head.weight"], p["head.bias"])
    mean, raw = out.chunk(2, dim=-1)
    return mean, F.softplus(raw) * (0.3 / math.log(2.0)) + 1e-3


def member_q(p: dict, e: int, obs: th.Tensor, actions: th.Tensor, n_hidden: int) -> th.Tensor:
    """Q of ensemble member e at (B, d) x (B, A), one nn.Linear-like layer at a time."""
    weight = th.cat([p["first_obs"][e], p["first_act"][e]], dim=0)  # (d + A, w1)
    h = th.cat([obs, actions], dim=-1) @ weight + p["first_bias"][e, 0]
    h = F.layer_norm(h, h.shape[-1:]) * p["first_norm.weight"][e, 0] + p["first_norm.bias"][e, 0]
    h = th.tanh(h)
    for k in range(n_hidden):
        h = F.elu(h @ p[f"hidden.{k}.weight"][e] + p[f"hidden.{k}.bias"][e, 0])
    return (h @ p["out.weight"][e] + p["out.bias"][e, 0]).squeeze(-1) * p["output_scale"][e]


def head_q(p: dict, head: int, n_critics: int, is_cost: bool, obs, actions, n_hidden: int) -> th.Tensor:
    """Twin minimum for reward heads, twin maximum for the cost head."""
    twins = [member_q(p, head * n_critics + t, obs, actions, n_hidden) for t in range(n_critics)]
    out = twins[0]
    for q in twins[1:]:
        out = th.maximum(out, q) if is_cost else th.minimum(out, q)
    return out


def dual_temperature(q: np.ndarray, epsilon: float) -> float:
    """argmin_eta eta*eps + eta*mean_B[logsumexp_N(q/eta) - log N] on [1e-6, 1e6] (scipy)."""
    q = q.astype(np.float64)

    def dual(log_eta: float) -> float:
        eta = math.exp(log_eta)
        z = q / eta
        top = z.max(axis=0)
        lse = top + np.log(np.exp(z - top).sum(axis=0))
        return eta * epsilon + eta * float(np.mean(lse - math.log(q.shape[0])))

    result = minimize_scalar(
        dual,
        bounds=(math.log(1e-6), math.log(1e6)),
        method="bounded",
        options={"xatol": 1e-10, "maxiter": 2000},
    )
    return math.exp(result.x)


class Reference:
    """A plain copy of the model's state and its update."""

    def __init__(self, model: MPAC):
        self.model = model
        clone = lambda module: {k: v.detach().clone() for k, v in module.named_parameters()}  # noqa: E731
        self.critic = clone(model.critic)
        self.critic["output_scale"] = model.critic.output_scale.clone()  # a buffer, not trained
        self.critic_t = {k: v.detach().clone() for k, v in model.critic_target.state_dict().items()}
        self.actor = clone(model.actor)
        self.actor_t = {k: v.detach().clone() for k, v in model.actor_target.state_dict().items()}
        for p in (*self.critic.values(), *self.actor.values()):
            p.requires_grad_(True)
        self.raw_mean = model.raw_dual_kl_mean.detach().clone().requires_grad_(True)
        self.raw_std = model.raw_dual_kl_std.detach().clone().requires_grad_(True)
        self.adam_state: dict[int, tuple[th.Tensor, th.Tensor, int]] = {}
        self.sgd = model.actor.optimizer.__class__ is th.optim.SGD

    def _step(self, params: list[th.Tensor], lr: float, adam: bool) -> None:
        with th.no_grad():
            for p in params:
                if p.grad is None:
                    continue
                if not adam:
                    p -= lr * p.grad
                else:  # Adam(betas=(0.9, 0.999), eps=1e-8), written out
                    m, v, t = self.adam_state.get(id(p), (th.zeros_like(p), th.zeros_like(p), 0))
                    t += 1
                    m = 0.9 * m + 0.1 * p.grad
                    v = 0.999 * v + 0.001 * p.grad.square()
                    m_hat, v_hat = m / (1 - 0.9**t), v / (1 - 0.999**t)
                    p -= lr * m_hat / (v_hat.sqrt() + 1e-8)
                    self.adam_state[id(p)] = (m, v, t)
                p.grad = None

    def update(self, data, seed: int) -> dict[str, float]:
        model = self.model
        m = len(model.component_risks)
        n_c, gamma, lr = model.n_critics, model.gamma, model.lr_schedule(1.0)
        n_hidden, n_actor = len(model.critic.hidden), len(model.policy.actor_arch)
        obs, next_obs, actions = data.observations, data.next_observations, data.actions
        batch, d = obs.shape
        a_dim = actions.shape[1]
        th.manual_seed(seed)
        # --- risk-aware targets (Eq. 7, 8, 29)
        if model.robust:
            n = model.n_perturbations
            u = th.rand((n, batch, d))
            x = model.perturbation_epsilon * (2.0 * u - 1.0)
            states = [obs + (next_obs - obs) * (1.0 + x[k]) for k in range(n)]
        else:
            n, states = 1, [next_obs]
        k_samples = model.target_action_samples
        noise = th.randn((k_samples, batch, a_dim))  # the same draws for the n perturbed copies
        specs = [*model.component_risks, model.cost_risk]
        rewards = [data.vector_rewards[:, i] for i in range(m)] + [data.costs[:, 0]]
        targets = []
        with th.no_grad():
            for h in range(m + 1):
                is_cost = h == m
                samples = []
                for k in range(n):
                    mean_t, std_t = actor_forward(self.actor_t, states[k], n_actor)
                    values = []
                    for j in range(k_samples):  # E_{a'~pi}[Q(s', a')], actions clipped to the box
                        a_next = (mean_t + std_t * noise[j]).clamp(-1.0, 1.0)
                        values.append(head_q(self.critic_t, h, n_c, is_cost, states[k], a_next, n_hidden))
                    samples.append(sum(values) / k_samples)
                w = [g_risk(specs[h], i / n) - g_risk(specs[h], (i - 1) / n) for i in range(1, n + 1)]
                rho = th.empty(batch)
                for b in range(batch):
                    values = sorted((float(s[b]) for s in samples), reverse=is_cost)  # worst first
                    rho[b] = sum(wi * vi for wi, vi in zip(w, values, strict=True))
                target = rewards[h] + gamma * (1.0 - data.dones[:, 0]) * rho
                if model.clip_td_targets:  # SafePointMass: every reward and the cost in [0, 1]
                    target = target.clamp(0.0, 1.0 / (1.0 - gamma))
                targets.append(target)
        # --- critic step
        losses = []
        for h in range(m + 1):
            loss_h = 0.0
            for t in range(n_c):
                q = member_q(self.critic, h * n_c + t, obs, actions, n_hidden)
                scale = self.critic["output_scale"][h * n_c + t]  # the loss in the head's own units
                loss_h = loss_h + 0.5 * ((q - targets[h]) / scale).square().mean()
            losses.append(loss_h)
        sum(losses).backward()
        self._step([p for k, p in self.critic.items() if k != "output_scale"], lr, adam=not self.sgd)
        # --- influence weights (Eq. 9-10), one fixed-point step from uniform weights
        if model.weighting == "fixed":
            phi = th.full((m, batch), 1.0 / m)
        elif m == 1:
            phi = th.ones(1, batch)
        else:
            with th.no_grad():
                a_mean = actor_forward(self.actor, obs, n_actor)[0].clamp(-1.0, 1.0)
            norms = []
            for i in range(m):
                a = a_mean.clone().requires_grad_(True)
                q_i = head_q(self.critic, i, n_c, False, obs, a, n_hidden)
                (grad,) = th.autograd.grad(q_i.sum(), a)
                norms.append(grad.norm(dim=-1))
            scores = th.stack([(1.0 / m) * norm / model.influence_tau for norm in norms])
            phi = th.exp(scores) / th.exp(scores).sum(0)
        # --- E-step (composite Q, Eq. 11; CRPO switch; temperatures): the online critics just updated
        with th.no_grad():
            mean_t, std_t = actor_forward(self.actor_t, obs, n_actor)
            sampled = mean_t + std_t * th.randn((model.n_action_samples, batch, a_dim))
            scored = sampled.clamp(-1.0, 1.0)  # the critics see actions in the box
            q_heads = [
                th.stack(
                    [
                        head_q(self.critic, h, n_c, h == m, obs, scored[k], n_hidden)
                        for k in range(model.n_action_samples)
                    ]
                )
                for h in range(m + 1)
            ]
            q_reward = sum(phi[i] * q_heads[i] for i in range(m))
            q_cost = q_heads[m]
            cost_estimate = float(q_cost.mean())
            use_cost = model.safety == "crpo" and cost_estimate > model.cost_budget
            objective = -q_cost if use_cost else q_reward
            eta = dual_temperature(objective.numpy(), model.kl_epsilon)
            weights = th.softmax(objective / eta, dim=0)
            penalty = -(sampled - sampled.clamp(-1.0, 1.0)).norm(dim=-1)
            eta_pen = dual_temperature(penalty.numpy(), model.action_penalty_epsilon)
            weights = weights + th.softmax(penalty / eta_pen, dim=0)
        # --- M-step with decoupled KL duals
        mean, std = actor_forward(self.actor, obs, n_actor)

        def log_prob(mu, sigma):
            density = -0.5 * ((sampled - mu) / sigma).square() - sigma.log() - 0.5 * math.log(2 * math.pi)
            return density.sum(-1)

        nll = -(weights * (log_prob(mean, std_t) + log_prob(mean_t, std))).sum(0).mean()
        kl_mean = (0.5 * ((mean - mean_t) / std_t).square()).mean(0)  # per action dimension
        ratio = std_t / std
        kl_std = (0.5 * (ratio.square() - 1.0) - ratio.log()).mean(0)
        alpha_mean, alpha_std = F.softplus(self.raw_mean), F.softplus(self.raw_std)
        actor_loss = nll + (alpha_mean.detach() * kl_mean).sum() + (alpha_std.detach() * kl_std).sum()
        # The bounds hold for the KL summed over the action dimensions (kl_per_dim_total)
        bound_mean, bound_std = model.kl_mean_epsilon / a_dim, model.kl_std_epsilon / a_dim
        dual_loss = (alpha_mean * (bound_mean - kl_mean.detach())).sum()
        dual_loss = dual_loss + (alpha_std * (bound_std - kl_std.detach())).sum()
        (actor_loss + dual_loss).backward()
        if model.max_grad_norm is not None:  # the actor's gradient, clipped to its global norm
            with th.no_grad():
                norm = th.sqrt(sum(p.grad.square().sum() for p in self.actor.values()))
                for p in self.actor.values():
                    p.grad.mul_(min(1.0, model.max_grad_norm / (float(norm) + 1e-6)))
        self._step(list(self.actor.values()), lr, adam=not self.sgd)
        self._step([self.raw_mean, self.raw_std], model.dual_lr, adam=True)
        # --- EMA targets
        with th.no_grad():
            for online, target in ((self.critic, self.critic_t), (self.actor, self.actor_t)):
                for k, p in online.items():
                    if k != "output_scale":
                        target[k].mul_(1 - model.tau).add_(model.tau * p)
        return {
            "critic_loss": float(sum(losses).detach()),
            "actor_loss": float(actor_loss.detach()),
            "temperature": eta,
            "temperature_penalty": eta_pen,
            "cost_estimate": cost_estimate,
            "cost_mode_fraction": float(use_cost),
            **{f"phi_{name}": float(phi[i].mean()) for i, name in enumerate(model.component_names)},
        }


# ---------------------------------------------------------------------------------------- tests


def make_model(
    cls=MPAC, optimizer=th.optim.SGD, cost_bias=None, compile_critic=False, fused_kernels=False, **kwargs
) -> MPAC:
    model = cls(
        "MlpPolicy",
        SafePointMassEnv(),
        learning_starts=200,
        train_freq=10,
        batch_size=BATCH,
        n_action_samples=N_ACTIONS,
        n_perturbations=N_PERT,
        buffer_size=500,
        learning_rate=0.05 if optimizer is th.optim.SGD else 1e-3,
        policy_kwargs=dict(
            net_arch=ARCH,
            optimizer_class=optimizer,
            compile_critic=compile_critic,
            fused_kernels=fused_kernels,
        ),
        seed=0,
        **kwargs,
    )
    model.set_logger(configure(None, ["csv"]))
    model.learn(120)  # fills the buffer, no update (learning_starts)
    with th.no_grad():  # larger output layers than the small final init: non-trivial gradients
        for critic in (model.critic, model.critic_target):
            critic.out.weight.mul_(300.0)
        if cost_bias is not None:  # the cost head's members are the last n_critics
            for critic in (model.critic, model.critic_target):
                critic.out.bias[-model.n_critics :] = cost_bias
    model._refresh_value_scale()  # the output scales from the buffer's returns, before the reference copies
    assert not th.equal(model.critic.output_scale, th.ones_like(model.critic.output_scale))
    return model


def run_and_compare(model: MPAC, n_updates: int = 2) -> list[dict[str, float]]:
    reference = Reference(model)
    batches = [model.replay_buffer.sample(BATCH) for _ in range(n_updates)]
    all_stats = []
    for index, batch in enumerate(batches):
        model.replay_buffer.sample = lambda *args, _batch=batch, **kwargs: _batch
        th.manual_seed(100 + index)
        model.train(1, BATCH)
        logged = dict(model.logger.name_to_value)
        expected = reference.update(batch, seed=100 + index)
        for name, value in expected.items():
            rtol = 1e-3 if name.startswith("temperature") else 1e-4
            assert logged[f"train/{name}"] == pytest.approx(value, rel=rtol, abs=1e-6), (name, index)
        for name, p in model.critic.named_parameters():
            th.testing.assert_close(p.detach(), reference.critic[name].detach(), rtol=1e-4, atol=2e-5)
        # The targets move by tau * step only: a tighter tolerance, or a wrong EMA would pass
        for name, p in model.critic_target.state_dict().items():
            th.testing.assert_close(p, reference.critic_t[name], rtol=1e-6, atol=1e-7)
        for name, p in model.actor_target.state_dict().items():
            th.testing.assert_close(p, reference.actor_t[name], rtol=1e-6, atol=1e-7)
        for name, p in model.actor.named_parameters():
            th.testing.assert_close(p.detach(), reference.actor[name].detach(), rtol=1e-4, atol=2e-5)
        th.testing.assert_close(model.raw_dual_kl_mean.detach(), reference.raw_mean.detach())
        th.testing.assert_close(model.raw_dual_kl_std.detach(), reference.raw_std.detach())
        all_stats.append(expected)
    return all_stats


@pytest.mark.parametrize("chunk_rows", [None, 16, 5])
def test_mpac_update_matches_reference(chunk_rows):
    model = make_model()
    if chunk_rows is not None:  # no-grad critic calls in chunks (targets: 48 rows, E-step: 64 rows)
        model.critic.max_chunk_rows = model.critic_target.max_chunk_rows = chunk_rows
    before = copy.deepcopy(model.policy.state_dict())
    stats = run_and_compare(model)
    assert model.robust and model.weighting == "influence"
    # The update did move the parameters, and the influence weights are not uniform
    state = model.policy.state_dict()
    moved = [not th.equal(p, before[k]) for k, p in state.items() if "output_scale" not in k]
    assert all(moved)
    assert abs(stats[-1]["phi_goal"] - 0.5) > 1e-4


def test_adam_update_matches_reference():
    run_and_compare(make_model(optimizer=th.optim.Adam))


@pytest.mark.parametrize("cost_limit, mode", [(0.0, 1.0), (100.0, 0.0)])
def test_crpo_modes_match_reference(cost_limit, mode):
    # Cost head outputs near 5: above the budget 0 (cost mode), below the budget 10 (reward mode)
    model = make_model(CRPO, cost_bias=5.0, cost_limit=cost_limit)
    stats = run_and_compare(model)
    assert [s["cost_mode_fraction"] for s in stats] == [mode, mode]


@needs_cpu_toolchain  # torch.compile on a CPU builds C++ too
def test_compiled_target_critic_matches_reference(tmp_path):
    model = make_model(compile_critic=True)
    model.critic_target.max_chunk_rows = 16  # chunked and compiled (targets: 48 rows, E-step: 64)
    run_and_compare(model)
    model.save(tmp_path / "compiled")
    loaded = MPAC.load(tmp_path / "compiled", env=SafePointMassEnv())
    assert loaded.policy.compile_critic
    obs = th.randn(5, 4)
    with th.no_grad():
        th.testing.assert_close(loaded.critic_target(obs, obs[:, :2]), model.critic_target(obs, obs[:, :2]))


@needs_cpu_toolchain
def test_fused_cpu_kernels_match_reference(tmp_path):
    model = make_model(fused_kernels=True)
    model.critic_target.max_chunk_rows = 16  # chunked and fused
    assert model.critic_target.fused_kernels
    run_and_compare(model)
    model.save(tmp_path / "fused")
    loaded = MPAC.load(tmp_path / "fused", env=SafePointMassEnv())
    assert loaded.policy.fused_kernels and loaded.critic_target.fused_kernels


def test_fixed_weights_without_perturbations_match_reference():
    run_and_compare(make_model(weighting="fixed", robust=False, cost_bias=5.0, cost_limit=0.0))


class HostReads(TorchDispatchMode):
    """
    Collects the ops that read tensor values back to the host (a device sync on an accelerator).

    Reads made by ``torch.optim`` are skipped: Adam reads its step counter, which lives on the CPU
    also when the parameters are on a GPU (not ``capturable``), so that read is no device sync.
    """

    SYNCING = ("_local_scalar_dense", "is_nonzero", "nonzero", "masked_select", "item")

    def __init__(self) -> None:
        super().__init__()
        self.reads: list[str] = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
        if func.__name__.split(".")[0] in self.SYNCING:
            in_optimizer = any("torch/optim/" in frame.filename for frame in traceback.extract_stack())
            if not in_optimizer:
                self.reads.append(func.__name__)
        return func(*args, **(kwargs or {}))


@pytest.mark.parametrize("safety", ["crpo", "lagrangian", None])
def test_update_reads_nothing_back_to_the_host(safety):
    model = make_model(safety=safety)
    data = model.replay_buffer.sample(BATCH)
    noise = model._draw_noise(BATCH)
    rng_state = th.get_rng_state()
    with HostReads() as mode:
        model._update(data, noise)
    assert mode.reads == []
    # All its randomness is the pre-drawn noise (what a CUDA graph replays with new values)
    assert th.equal(th.get_rng_state(), rng_state)
    # The detector works: an explicit .item() is seen
    with HostReads() as mode:
        data.costs.sum().item()
    assert mode.reads == ["_local_scalar_dense.default"]
