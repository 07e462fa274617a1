"""Fused CPU kernels of the critic's no-grad path (``MPACPolicy(fused_kernels=True)``, opt-in).

On a CPU the E-step's element-wise work runs at memory speed: eager PyTorch makes one pass over the
``(E, rows, 256)`` activations per operation (bias, clamp, exp, subtract, maximum for one ELU layer;
layer norm, affine, tanh for the first). These two kernels do each layer's element-wise work in one
pass per row, while the row is in the L1 cache:

- :func:`bias_elu_`: ``h <- elu(h + bias)`` (``max(x, exp(min(x, 0)) - 1)``, as ``policies.elu_``);
- :class:`BiasELU`: the same as an autograd function (the critic's training path): the forward is
  :func:`bias_elu_` on the fresh matmul output, the backward one pass ``gy * (y > 0 ? 1 : y + 1)``;
- :func:`ln_affine_tanh_`: ``h <- tanh(layer_norm(h [+ obs]) * gamma + beta)`` (biased variance, as
  ``F.layer_norm``); the optional ``obs`` is the first layer's observation block, one row per state,
  added to the action block of every sampled action (saves the copy of that block).

They are compiled on first use with ``torch.utils.cpp_extension.load_inline`` (a C++ compiler and
ninja are needed; about 20 s once per Python environment, announced on stderr, then cached by torch
in ``~/.cache/torch_extensions`` under :func:`build_name`), with
``-O3 -march=native -ffast-math``: results equal the eager formulas to a few float32 ulps, not bit for
bit (``tests/test_cpu_kernels.py``). Rows run in parallel on torch's intra-op threads.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path
from types import ModuleType

import torch as th

_SOURCE = r"""
#include <torch/extension.h>
#include <ATen/Parallel.h>
#include <cmath>

// h (E, R, W) contiguous float32, bias (E, 1, W) contiguous: h <- elu(h + bias), in place
void bias_elu_(torch::Tensor h, torch::Tensor bias) {
  const int64_t E = h.size(0), R = h.size(1), W = h.size(2);
  float* hp = h.data_ptr<float>();
  const float* bp = bias.data_ptr<float>();
  at::parallel_for(0, E * R, 16, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      float* x = hp + row * W;
      const float* b = bp + (row / R) * W;
      #pragma omp simd
      for (int64_t j = 0; j < W; ++j) {
        const float v = x[j] + b[j];
        x[j] = std::fmax(v, std::exp(std::fmin(v, 0.0f)) - 1.0f);
      }
    }
  });
}

// ELU backward from the output: gx = gy * (y > 0 ? 1 : y + 1), all (N,) contiguous
torch::Tensor elu_backward(torch::Tensor gy, torch::Tensor y) {
  auto gx = torch::empty_like(gy);
  const int64_t N = gy.numel();
  const float* g = gy.data_ptr<float>();
  const float* v = y.data_ptr<float>();
  float* o = gx.data_ptr<float>();
  at::parallel_for(0, N, 4096, [&](int64_t begin, int64_t end) {
    #pragma omp simd
    for (int64_t i = begin; i < end; ++i) o[i] = v[i] > 0.0f ? g[i] : g[i] * (v[i] + 1.0f);
  });
  return gx;
}

// h (E, R, W): h <- tanh(layer_norm(h + obs) * gamma + beta), in place; gamma, beta (E, 1, W);
// obs (E, B, W) with rows of W contiguous floats (any stride between members) is added to row r of
// each member as obs row r % B; with_obs false skips it
void ln_affine_tanh_(torch::Tensor h, torch::Tensor obs, bool with_obs, torch::Tensor gamma,
                     torch::Tensor beta, double eps) {
  const int64_t E = h.size(0), R = h.size(1), W = h.size(2);
  float* hp = h.data_ptr<float>();
  const float* op = obs.data_ptr<float>();
  const int64_t B = obs.size(1), obs_stride = obs.stride(0);
  const float* gp = gamma.data_ptr<float>();
  const float* bp = beta.data_ptr<float>();
  const float feps = static_cast<float>(eps);
  at::parallel_for(0, E * R, 16, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      float* x = hp + row * W;
      const float* g = gp + (row / R) * W;
      const float* b = bp + (row / R) * W;
      if (with_obs) {
        const float* o = op + (row / R) * obs_stride + ((row % R) % B) * W;
        #pragma omp simd
        for (int64_t j = 0; j < W; ++j) x[j] += o[j];
      }
      float sum = 0.0f;
      #pragma omp simd reduction(+:sum)
      for (int64_t j = 0; j < W; ++j) sum += x[j];
      const float mean = sum / W;
      float squares = 0.0f;
      #pragma omp simd reduction(+:squares)
      for (int64_t j = 0; j < W; ++j) { const float d = x[j] - mean; squares += d * d; }
      const float rstd = 1.0f / std::sqrt(squares / W + feps);
      #pragma omp simd
      for (int64_t j = 0; j < W; ++j) x[j] = std::tanh((x[j] - mean) * rstd * g[j] + b[j]);
    }
  });
}
"""

_module: ModuleType | None = None


def load() -> ModuleType:
    """The compiled kernels (built on the first call, then cached); a clear error if they cannot be built."""
    global _module
    if _module is None:
        from torch.utils.cpp_extension import load_inline

        try:
            name = build_name()
            from torch.utils.cpp_extension import _get_build_directory

            if not list(Path(_get_build_directory(name, verbose=False)).glob("*.so")):
                print(
                    f"sb3_mpac: building the fused CPU kernels ({name}; once per Python environment and "
                    "instruction set, about 20 s)...",
                    file=sys.stderr,
                    flush=True,
                )
            _module = load_inline(
                name,
                cpp_sources=_SOURCE,
                functions=["bias_elu_", "ln_affine_tanh_", "elu_backward"],
                extra_cflags=["-O3", "-march=native", "-ffast-math", "-fopenmp"],
                extra_ldflags=["-fopenmp"],
            )
        except Exception as error:  # compiler, ninja or headers missing
            raise RuntimeError(
                "fused_kernels=True needs a C++ compiler (g++) and ninja (pip install ninja) to build "
                f"sb3_mpac's CPU kernels; build failed with: {error}. Use fused_kernels=False instead."
            ) from error
    return _module


def build_name() -> str:
    """
    Name of the kernels' build in torch's extension cache: one per instruction set (``-march=native``
    code) and Python environment (interpreter prefix and torch version), so that two environments on
    one machine do not rebuild over each other's build.
    """
    environment = f"{sys.prefix}|{th.__version__}|{sys.version_info[:2]}"
    digest = hashlib.sha1(environment.encode()).hexdigest()[:10]
    return f"sb3_mpac_cpu_kernels_{th.backends.cpu.get_cpu_capability().lower()}_{digest}"


def supports(x: th.Tensor) -> bool:
    """Whether the kernels take ``x``'s device and dtype (float32 on a CPU)."""
    return x.device.type == "cpu" and x.dtype == th.float32


def _check(h: th.Tensor, params: dict[str, th.Tensor]) -> None:
    if not supports(h) or h.dim() != 3 or not h.is_contiguous():
        raise ValueError(
            "h must be a contiguous float32 CPU tensor (E, rows, width), got "
            f"{h.dtype} {h.device} shape {tuple(h.shape)} contiguous={h.is_contiguous()}"
        )
    expected = (h.shape[0], 1, h.shape[2])
    for name, value in params.items():
        if value.device != h.device or value.dtype != h.dtype or tuple(value.shape) != expected:
            raise ValueError(
                f"{name} must be a float32 CPU tensor of shape {expected}, got {value.dtype} {value.device} "
                f"shape {tuple(value.shape)}"
            )


def bias_elu_(h: th.Tensor, bias: th.Tensor) -> th.Tensor:
    """``h <- elu(h + bias)`` in place (no autograd); ``h`` ``(E, rows, W)``, ``bias`` ``(E, 1, W)``."""
    _check(h, {"bias": bias})
    load().bias_elu_(h, bias.contiguous())
    return h


def ln_affine_tanh_(
    h: th.Tensor, gamma: th.Tensor, beta: th.Tensor, eps: float, obs: th.Tensor | None = None
) -> th.Tensor:
    """
    ``h <- tanh(layer_norm(h + obs) * gamma + beta)`` in place (no autograd).

    :param h: ``(E, rows, W)`` contiguous
    :param gamma: ``(E, 1, W)``
    :param beta: ``(E, 1, W)``
    :param eps: layer norm epsilon
    :param obs: optional ``(E, B, W)`` with ``rows % B == 0`` and contiguous rows (any member stride):
        row ``r`` of ``h`` gets ``obs`` row ``r % B`` added before the layer norm
    """
    _check(h, {"gamma": gamma, "beta": beta})
    if obs is not None:
        width = h.shape[2]
        bad = obs.device != h.device or obs.dtype != h.dtype or obs.dim() != 3
        bad = bad or obs.shape[0] != h.shape[0] or obs.shape[2] != width or h.shape[1] % obs.shape[1]
        if bad or obs.stride(2) != 1 or obs.stride(1) != width:
            raise ValueError(
                f"obs must be a float32 CPU tensor (E, B, W) = ({h.shape[0]}, B, {width}) with rows % B == 0 "
                f"and contiguous rows, got {obs.dtype} {obs.device} shape {tuple(obs.shape)} "
                f"strides {obs.stride()} for {h.shape[1]} rows"
            )
    load().ln_affine_tanh_(
        h, h if obs is None else obs, obs is not None, gamma.contiguous(), beta.contiguous(), float(eps)
    )
    return h


class BiasELU(th.autograd.Function):
    """
    ``elu(x + bias)`` with autograd, ``x`` ``(E, rows, W)`` overwritten (pass a fresh matmul output,
    which the matmul's backward does not need), ``bias`` ``(E, 1, W)``. First-order gradients only.
    """

    @staticmethod
    def forward(ctx, x: th.Tensor, bias: th.Tensor) -> th.Tensor:  # noqa: ANN001
        bias_elu_(x, bias.detach())
        ctx.mark_dirty(x)
        ctx.save_for_backward(x)
        return x

    @staticmethod
    @th.autograd.function.once_differentiable
    def backward(ctx, grad_y: th.Tensor) -> tuple[th.Tensor, th.Tensor]:  # noqa: ANN001
        (y,) = ctx.saved_tensors
        grad_x = load().elu_backward(grad_y.contiguous(), y)
        return grad_x, grad_x.sum(dim=1, keepdim=True)
