"""Policies for MPAC: MPO-style Gaussian actor and the multi-head critic ensemble (paper App. D.3).

Networks (MPAC paper App. D.3; as the RAMU reference implementation): hidden layers of 256 units (three
by default); the first layer is Linear -> LayerNorm -> tanh, the others Linear -> ELU; the final layer
has a small init.

The critic holds ``H = m + 1`` heads (m reward components, the cost head last) times
``n_critics`` twins as ONE ensemble of ``E = H * n_critics`` members with stacked weights
``(E, in, out)``: all heads and twins are evaluated by one batched matmul per layer, never by a
Python loop over heads. Member ``e`` is head ``e // n_critics``, twin ``e % n_critics``.
"""

import math
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_mpac.common import cpu_kernels

#: Actor std = softplus(raw) * INIT_STD / softplus(0) + MIN_STD, so it starts near 0.3 (RAMU reference)
INIT_STD = 0.3
MIN_STD = 1e-3
#: Final layers are initialised uniformly in [-FINAL_INIT, FINAL_INIT] ("small final init")
FINAL_INIT = 1e-3


def _check_net_arch(net_arch: Any, name: str) -> list[int]:
    if (
        not isinstance(net_arch, list | tuple)
        or len(net_arch) == 0
        or not all(isinstance(width, int) and width > 0 for width in net_arch)
    ):
        raise ValueError(
            f"{name} must be a non-empty list of positive widths, e.g. [256, 256, 256], got {net_arch!r}"
        )
    return list(net_arch)


class GaussianActor(nn.Module):
    """
    Diagonal Gaussian policy ``N(mu(s), diag(sigma(s)^2))`` in the normalized action space [-1, 1]^A.

    The mean is not squashed (MPO); the std is ``softplus(.)`` scaled to start near 0.3 with a floor
    of 1e-3. Actions sent to the env are clipped to the Box by SB3's ``predict``.

    :param obs_dim: Flattened observation size
    :param action_dim: Action size A
    :param net_arch: Hidden layer widths
    """

    def __init__(self, obs_dim: int, action_dim: int, net_arch: list[int]):
        super().__init__()
        self.action_dim = action_dim
        layers: list[nn.Module] = [nn.Linear(obs_dim, net_arch[0]), nn.LayerNorm(net_arch[0]), nn.Tanh()]
        for width_in, width_out in zip(net_arch[:-1], net_arch[1:], strict=True):
            layers += [nn.Linear(width_in, width_out), nn.ELU()]
        self.latent = nn.Sequential(*layers)
        self.head = nn.Linear(net_arch[-1], 2 * action_dim)
        nn.init.uniform_(self.head.weight, -FINAL_INIT, FINAL_INIT)
        nn.init.zeros_(self.head.bias)
        self.std_scale = INIT_STD / math.log(2.0)  # softplus(0) = log 2

    #: No-grad calls on a CPU: each layer's element-wise work in one fused kernel (cpu_kernels)
    fused_kernels: bool = False

    def forward(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """:return: mean and std, each ``(..., A)``"""
        no_grad_2d = not th.is_grad_enabled() and obs.dim() == 2
        fused = self.fused_kernels and no_grad_2d and cpu_kernels.supports(obs)
        latent = self._latent_fused(obs) if fused else self.latent(obs)
        mean, raw_std = self.head(latent).chunk(2, dim=-1)
        return mean, F.softplus(raw_std) * self.std_scale + MIN_STD

    def _latent_fused(self, obs: th.Tensor) -> th.Tensor:
        """``self.latent(obs)`` for ``(B, d)`` float32 CPU inputs without autograd, one pass per layer."""
        first, norm = self.latent[0], self.latent[1]
        h = th.mm(obs.contiguous(), first.weight.T).unsqueeze(0)  # (1, B, w): an ensemble of one
        # The first bias enters as the kernel's one-row "observation block", added to every row
        gamma, beta, bias = (t.view(1, 1, -1) for t in (norm.weight, norm.bias, first.bias))
        cpu_kernels.ln_affine_tanh_(h, gamma, beta, norm.eps, obs=bias)
        for linear in self.latent[3::2]:
            h = cpu_kernels.bias_elu_(th.mm(h[0], linear.weight.T).unsqueeze(0), linear.bias.view(1, 1, -1))
        return h[0]

    def sample(
        self, obs: th.Tensor, n_samples: int | None = None, noise: th.Tensor | None = None
    ) -> th.Tensor:
        """
        Reparameterized samples ``mean + std * noise``, ``(B, A)`` or ``(n_samples, B, A)``.

        :param noise: standard normal draws of the output's shape; ``None`` draws them from the
            global torch RNG (the update passes pre-drawn noise, see ``MPAC._draw_noise``)
        """
        mean, std = self(obs)
        shape = mean.shape if n_samples is None else th.Size((n_samples, *mean.shape))
        if noise is None:
            noise = th.randn(shape, device=mean.device, dtype=mean.dtype)
        elif noise.shape != shape:
            raise ValueError(f"noise must have shape {tuple(shape)}, got {tuple(noise.shape)}")
        return mean + std * noise


def ensemble_matmul(x: th.Tensor, weight: th.Tensor) -> th.Tensor:
    """
    ``x`` ``(B, in)`` shared by all members or ``(E, B, in)`` per member, times ``weight`` ``(E, in, out)``.

    Both are one ``bmm`` (a shared input is broadcast over the members without a copy), so the
    result is a contiguous ``(E, B, out)``: the next element-wise ops and layer norm need no copy.

    :return: ``(E, B, out)``
    """
    if x.dim() == 2:
        x = x.expand(weight.shape[0], *x.shape)
    return th.bmm(x, weight)


class EnsembleLinear(nn.Module):
    """
    ``E`` independent linear layers with stacked weights ``(E, in, out)``, applied in one call.

    :param n_members: Ensemble size E
    :param in_features: Input size
    :param out_features: Output size
    """

    def __init__(self, n_members: int, in_features: int, out_features: int):
        super().__init__()
        self.weight = nn.Parameter(th.empty(n_members, in_features, out_features))
        self.bias = nn.Parameter(th.empty(n_members, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)  # nn.Linear's default init, per member
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: th.Tensor, n_members: int | None = None) -> th.Tensor:
        """
        :param x: ``(B, in)`` shared by all members, or ``(E', B, in)`` one input per member
        :param n_members: Evaluate only the first ``n_members`` members (default all)
        :return: ``(E', B, out)``
        """
        if x.dim() == 2:
            return ensemble_matmul(x, self.weight[:n_members]) + self.bias[:n_members]
        return th.baddbmm(self.bias[:n_members], x, self.weight[:n_members])


class EnsembleLayerNorm(nn.Module):
    """LayerNorm over the last dim with per-member affine parameters ``(E, 1, width)``."""

    def __init__(self, n_members: int, width: int, eps: float = 1e-5):
        super().__init__()
        self.weight = nn.Parameter(th.ones(n_members, 1, width))
        self.bias = nn.Parameter(th.zeros(n_members, 1, width))
        self.eps = eps
        # Shared identity affine for F.layer_norm: its CPU kernel without weight and bias takes a
        # slow (not vectorized) path, 2-3x slower; multiplying by 1 and adding 0 is exact
        self.register_buffer("_unit_weight", th.ones(width), persistent=False)
        self.register_buffer("_zero_bias", th.zeros(width), persistent=False)

    def forward(self, x: th.Tensor, n_members: int | None = None, inplace: bool = False) -> th.Tensor:
        """
        :param x: ``(E', B, width)``
        :param n_members: Use the affine parameters of the first ``n_members`` members (default all)
        :param inplace: Write the affine step into the normalized buffer (no autograd only)
        :return: ``(E', B, width)``
        """
        normalized = F.layer_norm(x, x.shape[-1:], self._unit_weight, self._zero_bias, self.eps)
        out = normalized if inplace else None
        return th.addcmul(self.bias[:n_members], normalized, self.weight[:n_members], out=out)


def elu_(x: th.Tensor) -> th.Tensor:
    """
    In-place ELU (alpha 1) without autograd: ``max(x, exp(min(x, 0)) - 1)``, since ``e^x - 1 >= x``.

    Equals ``F.elu`` up to float rounding (``exp(x) - 1`` instead of ``expm1(x)``: at most about
    6e-8 absolute) and is about 25% faster on a CPU, where ``expm1`` is much slower than ``exp``.
    """
    return th.maximum(x, x.clamp(max=0.0).exp_().sub_(1.0), out=x)


class EnsembleCritic(nn.Module):
    """
    All critic heads and twins of MPAC as one ensemble of ``E = n_heads * n_critics`` MLPs.

    The first layer is split into an observation part and an action part so that one (shared)
    observation batch can be combined with K action batches without repeating it (the E-step's
    N sampled actions per state).

    :param obs_dim: Flattened observation size d
    :param action_dim: Action size A
    :param n_heads: Number of heads H (m reward heads, cost head last)
    :param n_critics: Twins per head
    :param net_arch: Hidden layer widths

    Without autograd (targets, E-step) large inputs on a CPU are evaluated in chunks of at most
    ``max_chunk_rows`` rows per member, with in-place activations: the activations of a chunk stay in
    the CPU caches and no large buffer is allocated (and page-faulted) per layer. Every row is
    computed exactly as in one call; only the matmul blocking may differ (float rounding). On other
    devices (a GPU) the input goes through in one call: chunks would only add kernel launches.
    :meth:`compile_no_grad` additionally runs those chunks through ``torch.compile`` (fused
    element-wise work; the first calls compile, which takes tens of seconds on a CPU).
    """

    #: Rows per member of one no-grad chunk on a CPU (E x rows x 256 floats = 4 MiB for E = 8, rows = 512)
    max_chunk_rows: int = 512
    #: No-grad path on a CPU: the element-wise work of each layer in one fused kernel (cpu_kernels)
    fused_kernels: bool = False

    def __init__(self, obs_dim: int, action_dim: int, n_heads: int, n_critics: int, net_arch: list[int]):
        super().__init__()
        self.n_heads, self.n_critics = n_heads, n_critics
        self.n_members = n_heads * n_critics
        self.obs_dim = obs_dim
        first = EnsembleLinear(self.n_members, obs_dim + action_dim, net_arch[0])
        # Same init as one (obs_dim + A)-input layer, stored as two blocks
        self.first_obs = nn.Parameter(first.weight.data[:, :obs_dim].clone())
        self.first_act = nn.Parameter(first.weight.data[:, obs_dim:].clone())
        self.first_bias = nn.Parameter(first.bias.data.clone())
        self.first_norm = EnsembleLayerNorm(self.n_members, net_arch[0])
        self.hidden = nn.ModuleList(
            EnsembleLinear(self.n_members, w_in, w_out)
            for w_in, w_out in zip(net_arch[:-1], net_arch[1:], strict=True)
        )
        self.out = EnsembleLinear(self.n_members, net_arch[-1], 1)
        nn.init.uniform_(self.out.weight, -FINAL_INIT, FINAL_INIT)
        nn.init.zeros_(self.out.bias)
        # Q = network output * output_scale per member (MPAC's normalize_values sets it; 1 by default)
        self.register_buffer("output_scale", th.ones(self.n_members))
        # Scratch buffers of the eager no-grad path, reused across chunks and calls (see _scratch)
        self._workspace: dict[int, th.Tensor] = {}
        self._no_grad_forward = self._forward_workspace

    def use_fused_kernels(self, enable: bool = True) -> None:
        """
        Run the element-wise work of no-grad calls on CPU float32 tensors through
        ``sb3_mpac.common.cpu_kernels`` (built now if needed, which raises a clear error without a
        compiler), or through eager PyTorch again.
        """
        if enable:
            cpu_kernels.load()
        self.fused_kernels = enable

    def compile_no_grad(self, enable: bool = True) -> None:
        """
        Evaluate no-grad calls (targets, E-step) with ``torch.compile(self._forward)``, or eagerly again.

        :param enable: compile (True) or go back to eager evaluation (False)
        """
        eager = self._forward_workspace
        self._no_grad_forward = th.compile(self._forward, dynamic=False) if enable else eager

    def _load_from_state_dict(self, state_dict: dict[str, Any], prefix: str, *args: Any, **kw: Any) -> None:
        # Models saved before output_scale existed: their critics had scale 1
        state_dict.setdefault(prefix + "output_scale", th.ones_like(self.output_scale))
        super()._load_from_state_dict(state_dict, prefix, *args, **kw)

    def __getstate__(self) -> dict[str, Any]:
        # A compiled function cannot be pickled or deep-copied: copies evaluate eagerly.
        # The scratch buffers are not state either.
        state = self.__dict__.copy()
        state.pop("_no_grad_forward", None)
        state.pop("_workspace", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._workspace = {}
        self._no_grad_forward = self._forward_workspace

    def forward(self, obs: th.Tensor, actions: th.Tensor, n_members: int | None = None) -> th.Tensor:
        """
        :param obs: ``(B, d)`` shared or ``(E', B, d)`` per member
        :param actions: ``(K * B, A)`` shared or ``(E', K * B, A)`` per member; row ``k * B + b`` goes
            with observation ``b`` (K = 1 for ordinary pairs)
        :param n_members: Evaluate only the first ``n_members`` members (e.g. the reward heads)
        :return: Q-values ``(E', K * B)``
        """
        n = self.n_members if n_members is None else n_members
        batch, rows = obs.shape[-2], actions.shape[-2]
        if rows % batch:
            raise ValueError(f"{rows} action rows cannot be paired with {batch} observations")
        # Observation block of the first layer, once per state (also when the actions come in chunks)
        if th.is_grad_enabled():
            h_obs = ensemble_matmul(obs, self.first_obs[:n]) + self.first_bias[:n]
            return self._forward(h_obs, actions, n)
        per_state = obs if obs.dim() == 3 else obs.expand(n, *obs.shape)
        h_obs = self._scratch(5, (n, batch, self.first_obs.shape[-1]), obs)
        h_obs = th.baddbmm(self.first_bias[:n], per_state, self.first_obs[:n], out=h_obs)
        one_call = obs.device.type != "cpu" or rows <= self.max_chunk_rows  # chunks: for CPU caches
        if one_call or obs.dim() != 2 or actions.dim() != 2:
            return self._no_grad_forward(h_obs, actions, n)
        if rows == batch:  # ordinary pairs: split states and actions together
            chunk = self.max_chunk_rows
            pairs = zip(h_obs.split(chunk, dim=1), actions.split(chunk), strict=True)
        else:  # K action batches per state: split whole action batches
            step = max(1, self.max_chunk_rows // batch) * batch
            pairs = ((h_obs, chunk) for chunk in actions.split(step))
        return th.cat([self._no_grad_forward(h, a, n) for h, a in pairs], dim=1)

    def _forward(self, h_obs: th.Tensor, actions: th.Tensor, n: int) -> th.Tensor:
        """
        The ensemble from the first layer's observation block ``h_obs`` ``(n, B, w1)`` (bias included)
        and the actions (see :meth:`forward`).
        """
        inplace = not th.is_grad_enabled()  # no autograd: activations may overwrite their input
        h_act = ensemble_matmul(actions, self.first_act[:n])
        batch, rows = h_obs.shape[1], h_act.shape[1]
        if rows != batch:  # K action batches per state (forward checked that B divides the rows)
            h = (h_act.view(n, rows // batch, batch, -1) + h_obs.unsqueeze(1)).view(n, rows, -1)
        else:
            h = h_act + h_obs
        h = self.first_norm(h, n, inplace=inplace)
        h = h.tanh_() if inplace else th.tanh(h)
        fused = self.fused_kernels and cpu_kernels.supports(h)
        for layer in self.hidden:
            if inplace:
                h = elu_(layer(h, n))
            elif fused:  # bias + ELU in one pass forward and one backward
                h = cpu_kernels.BiasELU.apply(th.bmm(h, layer.weight[:n]), layer.bias[:n])
            else:
                h = F.elu(layer(h, n))
        return self.out(h, n).squeeze(-1) * self.output_scale[:n, None]

    def _scratch(self, slot: int, shape: tuple[int, ...], like: th.Tensor) -> th.Tensor:
        """
        Scratch tensor ``shape`` of the no-grad path, a view of one flat buffer per ``slot`` that is
        kept across calls (grown when too small, reallocated on a new device or dtype).

        Reusing the memory matters on a CPU: freshly allocated multi-MiB buffers are returned to the
        OS and page-faulted again on every use (about 10^4 page faults per E-step otherwise).
        """
        numel = math.prod(shape)
        buffer = self._workspace.get(slot)
        fits = buffer is not None and buffer.numel() >= numel
        if not fits or buffer.device != like.device or buffer.dtype != like.dtype:
            buffer = th.empty(numel, device=like.device, dtype=like.dtype)
            self._workspace[slot] = buffer
        return buffer[:numel].view(shape)

    def _forward_workspace(self, h_obs: th.Tensor, actions: th.Tensor, n: int) -> th.Tensor:
        """
        No-grad :meth:`_forward` with every large intermediate in a reused scratch buffer: the
        observation block is copied into the first layer's buffer and the action product accumulated
        onto it (``baddbmm`` with ``out=`` its input), the hidden layers write into their buffers
        (``out=``), the activations run in place. Same operations as :meth:`_forward`
        (float rounding of the accumulation aside); only the small ``(n, rows)`` result is new memory.
        With ``fused_kernels`` each layer's element-wise work (observation block + layer norm + affine
        + tanh; bias + ELU) is one pass per row of ``sb3_mpac.common.cpu_kernels``.
        """
        batch, width, rows = h_obs.shape[1], h_obs.shape[2], actions.shape[-2]
        h = self._scratch(0, (n, rows, width), h_obs)
        per_member = actions if actions.dim() == 3 else actions.expand(n, *actions.shape)
        norm = self.first_norm
        fused = self.fused_kernels and cpu_kernels.supports(h)
        if fused:  # action block, then + observation block, layer norm, affine, tanh in one pass per row
            th.bmm(per_member, self.first_act[:n], out=h)
            h = cpu_kernels.ln_affine_tanh_(h, norm.weight[:n], norm.bias[:n], norm.eps, obs=h_obs)
        else:
            h.view(n, rows // batch, batch, width).copy_(h_obs.unsqueeze(1))
            th.baddbmm(h, per_member, self.first_act[:n], out=h)  # (not baddbmm_: FLOP counters skip it)
            # (native_layer_norm.out computes into a temporary and copies: slower than a new buffer)
            normalized = F.layer_norm(h, (width,), norm._unit_weight, norm._zero_bias, norm.eps)
            h = th.addcmul(norm.bias[:n], normalized, norm.weight[:n], out=normalized).tanh_()
        # The first layer's activations are in slot 0 (the fused path works in place there), so the
        # hidden layers write to slots 1, 0, 1, ...: a matmul must never write into its own input
        slot = 0
        for layer in self.hidden:
            slot = 1 - slot  # ping-pong between the two activation buffers
            out = self._scratch(slot, (n, rows, layer.weight.shape[-1]), h)
            if fused:  # bias and ELU in one pass per row
                h = cpu_kernels.bias_elu_(th.bmm(h, layer.weight[:n], out=out), layer.bias[:n])
                continue
            h = th.baddbmm(layer.bias[:n], h, layer.weight[:n], out=out)
            tmp = self._scratch(4, h.shape, h)
            # ELU in place (elu_): max(x, exp(min(x, 0)) - 1)
            th.maximum(h, th.clamp(h, max=0.0, out=tmp).exp_().sub_(1.0), out=h)
        return self.out(h, n).squeeze(-1).mul_(self.output_scale[:n, None])

    def rescale_outputs(self, scale: th.Tensor) -> None:
        """
        Set ``output_scale`` (E,) and divide the final layer by the change, so that the Q-values stay
        exactly what they were (the network then represents them in the new units).
        """
        with th.no_grad():
            ratio = self.output_scale / scale
            self.out.weight.mul_(ratio.view(-1, 1, 1))
            self.out.bias.mul_(ratio.view(-1, 1, 1))
            self.output_scale.copy_(scale)

    def heads(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Q-values of all members as ``(H, n_critics, rows)``."""
        return self(obs, actions).view(self.n_heads, self.n_critics, -1)


class MPACPolicy(BasePolicy):
    """
    Actor, target actor, critic ensemble and target critic ensemble of MPAC.

    Actions are produced in the normalized space [-1, 1]^A (what the replay buffer stores) and
    mapped to the Box by ``_predict``; SB3 clips them to the Box (``squash_output=False``).

    :param observation_space: Observation space
    :param action_space: Action space (Box with finite bounds)
    :param lr_schedule: Learning rate schedule (actor and critic)
    :param net_arch: Hidden widths, a list for both or ``dict(pi=[...], qf=[...])`` (default 3 x 256)
    :param n_heads: Critic heads H = m + 1 (m reward components plus the cost head)
    :param n_critics: Twins per head
    :param features_extractor_class: Features extractor (flattening by default)
    :param features_extractor_kwargs: Its keyword arguments
    :param normalize_images: Divide image observations by 255
    :param optimizer_class: Optimizer of actor and critic
    :param optimizer_kwargs: Its keyword arguments
    :param compile_critic: Run the target critic's no-grad evaluations (TD targets, E-step) through
        ``torch.compile`` (:meth:`EnsembleCritic.compile_no_grad`); off by default because the first
        updates then spend tens of seconds compiling
    :param fused_kernels: On a CPU, do the element-wise work of those evaluations (and the critic's
        training-path ELU) in fused C++ kernels (``sb3_mpac.common.cpu_kernels``; needs a C++ compiler
        and ninja, built once in about 20 s). Off by default (for the policy alone and in ``MPAC``, which
        refuses ``True`` on a device other than the CPU)
    """

    actor: GaussianActor
    actor_target: GaussianActor
    critic: EnsembleCritic
    critic_target: EnsembleCritic

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        n_heads: int = 2,
        n_critics: int = 2,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        compile_critic: bool = False,
        fused_kernels: bool = False,
    ):
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=False,
            normalize_images=normalize_images,
        )
        if not isinstance(action_space, spaces.Box):
            raise ValueError(f"MPACPolicy needs a Box action space, got {action_space}")
        if net_arch is None:
            net_arch = [256, 256, 256]
        if isinstance(net_arch, dict):
            unknown = set(net_arch) - {"pi", "qf"}
            if unknown or not {"pi", "qf"} <= set(net_arch):
                raise ValueError(
                    f"net_arch as a dict needs exactly the keys 'pi' and 'qf', got {sorted(net_arch)}"
                )
            actor_arch, critic_arch = net_arch["pi"], net_arch["qf"]
        else:
            actor_arch = critic_arch = net_arch
        self.net_arch = net_arch
        self.actor_arch = _check_net_arch(actor_arch, "net_arch (pi)")
        self.critic_arch = _check_net_arch(critic_arch, "net_arch (qf)")
        if n_heads < 2:
            raise ValueError(f"n_heads must be at least 2 (one reward head and the cost head), got {n_heads}")
        if n_critics < 1:
            raise ValueError(f"n_critics must be at least 1, got {n_critics}")
        self.n_heads, self.n_critics = n_heads, n_critics
        if not isinstance(compile_critic, bool):
            raise TypeError(f"compile_critic must be a bool, got {compile_critic!r}")
        self.compile_critic = compile_critic
        if not isinstance(fused_kernels, bool):
            raise TypeError(f"fused_kernels must be a bool, got {fused_kernels!r}")
        if fused_kernels and compile_critic:
            raise ValueError("fused_kernels and compile_critic both replace the eager no-grad path: pick one")
        self.fused_kernels = fused_kernels
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        # The features extractor is a plain flatten (no parameters), shared by all networks
        self.features_extractor = self.make_features_extractor()
        obs_dim = self.features_extractor.features_dim
        action_dim = int(np.prod(self.action_space.shape))
        self.actor = GaussianActor(obs_dim, action_dim, self.actor_arch)
        self.actor_target = GaussianActor(obs_dim, action_dim, self.actor_arch)
        self.actor_target.load_state_dict(self.actor.state_dict())
        critic_args = (obs_dim, action_dim, self.n_heads, self.n_critics, self.critic_arch)
        self.critic = EnsembleCritic(*critic_args)
        self.critic_target = EnsembleCritic(*critic_args)
        self.critic_target.load_state_dict(self.critic.state_dict())
        if self.compile_critic:
            self.critic_target.compile_no_grad()
        if self.fused_kernels:
            self.use_fused_kernels()
        self.actor_target.requires_grad_(False)
        self.critic_target.requires_grad_(False)
        lr, kwargs = lr_schedule(1), self._optimizer_kwargs()
        self.actor.optimizer = self.optimizer_class(self.actor.parameters(), lr=lr, **kwargs)
        self.critic.optimizer = self.optimizer_class(self.critic.parameters(), lr=lr, **kwargs)
        low, high = self.action_space.low, self.action_space.high
        self.register_buffer("action_low", th.as_tensor(low, dtype=th.float32), persistent=False)
        self.register_buffer("action_high", th.as_tensor(high, dtype=th.float32), persistent=False)

    def use_fused_kernels(self, enable: bool = True) -> None:
        """
        Switch the no-grad paths of actors and critics and the critic's training-path ELU to the fused
        CPU kernels (``sb3_mpac.common.cpu_kernels``, built now if needed: a ``RuntimeError`` naming
        the missing compiler otherwise), or back to eager PyTorch. The constructor argument
        ``fused_kernels`` (what is saved) is not changed.
        """
        for critic in (self.critic, self.critic_target):
            critic.use_fused_kernels(enable)
        self.actor.fused_kernels = self.actor_target.fused_kernels = enable

    def _optimizer_kwargs(self) -> dict[str, Any]:
        """
        ``optimizer_kwargs``, plus ``fused=True`` for Adam / AdamW unless ``fused`` or ``foreach`` is
        given: the same update rule in one kernel per parameter instead of about eight element-wise
        passes (CPU, paper-size critic: 3.4 -> 0.6 ms per step). The saved kwargs stay as given.
        """
        kwargs = dict(self.optimizer_kwargs)
        if self.optimizer_class in (th.optim.Adam, th.optim.AdamW) and not {"fused", "foreach"} & set(kwargs):
            kwargs["fused"] = True
        return kwargs

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                net_arch=self.net_arch,
                n_heads=self.n_heads,
                n_critics=self.n_critics,
                compile_critic=self.compile_critic,
                fused_kernels=self.fused_kernels,
                lr_schedule=self._dummy_schedule,  # dummy lr schedule, not needed for loading policy alone
                features_extractor_class=self.features_extractor_class,
                features_extractor_kwargs=self.features_extractor_kwargs,
                optimizer_class=self.optimizer_class,
                optimizer_kwargs=self.optimizer_kwargs,
            )
        )
        return data

    def obs_features(self, obs: PyTorchObs) -> th.Tensor:
        """Preprocessed, flattened observations ``(B, d)``."""
        return self.extract_features(obs, self.features_extractor)

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        features = self.obs_features(observation)
        if deterministic:
            action = self.actor(features)[0]
        else:
            action = self.actor.sample(features)
        # From the normalized space [-1, 1] to the Box (predict() then clips to the Box)
        return self.action_low + 0.5 * (action + 1.0) * (self.action_high - self.action_low)

    def set_training_mode(self, mode: bool) -> None:
        self.actor.train(mode)
        self.critic.train(mode)
        self.training = mode


MlpPolicy = MPACPolicy
