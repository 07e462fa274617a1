"""CUDA-graph capture of a training step (``MPAC(cuda_graph=True)``).

An MPAC update launches about 600 small kernels (580 ATen ops on a GPU's path, counted on the meta
device by scripts/benchmark.py); on a GPU their launch and Python dispatch cost, not the arithmetic,
bounds the update rate. A CUDA graph records the kernels of one update once and replays them with a
single launch. That needs a step that

- reads its inputs only from tensors (here: the replay sample and the update's pre-drawn noise,
  copied into the graph's own input tensors before every replay),
- never synchronises with the host (no ``.item()``, no data-dependent Python branches: the update
  has none: ``tests/test_update_equivalence.py`` checks it on the CPU, ``tests/test_cuda.py`` on the
  meta device), and
- uses optimizers with ``capturable=True`` (their step counters on the device) and a constant
  learning rate (a Python float is baked into the captured kernels).

:class:`CapturedStep` runs the first calls eagerly on a side stream (CUDA's warm-up requirement:
lazily created optimizer state and library workspaces), captures the next call and replays it.
Every call executes the step exactly once on its own inputs, so training with and without the
graph is the same computation.
"""

from collections.abc import Callable, Sequence

import torch as th


class CapturedStep:
    """
    ``step(*inputs) -> th.Tensor`` through one CUDA graph, re-captured when the input layout changes.

    :param step: The function to capture; it must only read its tensor arguments and module state
        (parameters, optimizer state, buffers), all on one CUDA device
    :param warmup: Eager calls (on a side stream) before the capture (>= 1)
    """

    def __init__(self, step: Callable[..., th.Tensor], warmup: int = 3):
        if isinstance(warmup, bool) or not isinstance(warmup, int) or warmup < 1:
            raise ValueError(f"warmup must be an integer >= 1, got {warmup!r}")
        self.step = step
        self.warmup = warmup
        self.reset()

    def reset(self) -> None:
        """Forget the graph (e.g. after the parameters or optimizer state were replaced)."""
        self.graph: th.cuda.CUDAGraph | None = None
        self._layout: tuple | None = None
        self._static_inputs: list[th.Tensor] = []
        self._static_output: th.Tensor | None = None
        self.n_eager = 0
        self.n_replays = 0

    def __call__(self, *inputs: th.Tensor) -> th.Tensor:
        layout = self._check(inputs)
        if layout != self._layout:
            self.reset()
            self._layout = layout
        if self.graph is None:
            if self.n_eager < self.warmup:
                return self._eager(inputs)
            self._capture(inputs)
        else:
            for static, value in zip(self._static_inputs, inputs, strict=True):
                static.copy_(value)
        assert self.graph is not None and self._static_output is not None
        self.graph.replay()
        self.n_replays += 1
        return self._static_output.clone()

    @staticmethod
    def _check(inputs: Sequence[th.Tensor]) -> tuple:
        for index, value in enumerate(inputs):
            if not isinstance(value, th.Tensor) or value.device.type != "cuda":
                what = f"a {value.device} tensor" if isinstance(value, th.Tensor) else type(value).__name__
                raise ValueError(f"CapturedStep inputs must be CUDA tensors; input {index} is {what}")
        return tuple((tuple(v.shape), v.dtype, v.device) for v in inputs)

    def _eager(self, inputs: Sequence[th.Tensor]) -> th.Tensor:
        stream = th.cuda.Stream()
        stream.wait_stream(th.cuda.current_stream())
        with th.cuda.stream(stream):
            out = self.step(*inputs)
        th.cuda.current_stream().wait_stream(stream)
        self.n_eager += 1
        return out

    def _capture(self, inputs: Sequence[th.Tensor]) -> None:
        # Capturing records the kernels without running them: the replay right after runs this call
        self._static_inputs = [value.clone() for value in inputs]
        graph = th.cuda.CUDAGraph()
        with th.cuda.graph(graph):
            self._static_output = self.step(*self._static_inputs)
        self.graph = graph
