"""CUDA checks of the update: no host synchronisation, CUDA-graph replay == eager, CPU == GPU.

Skipped without a CUDA device; ``scripts/gpu_check.sh`` runs them with the GPU benchmark. Two checks
need no GPU and run everywhere: :class:`CapturedStep`'s input check, and the update on PyTorch's
``meta`` device, which holds no data, so every host read and every CPU tensor mixed into the update
fails there as it would stall (or break a graph capture) on a GPU.
"""

import traceback

import pytest
import torch as th
from stable_baselines3.common.logger import configure
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_leaves

from sb3_mpac import CRPO, MPO, RAMU, VDSafe
from sb3_mpac.common.graphs import CapturedStep
from sb3_mpac.envs.toy import SafePointMassEnv
from sb3_mpac.mpac import MPAC

needs_cuda = pytest.mark.skipif(not th.cuda.is_available(), reason="needs a CUDA device")

SMALL = dict(
    learning_starts=200,
    train_freq=10,
    batch_size=32,
    buffer_size=1_000,
    n_action_samples=6,
    n_perturbations=3,
    policy_kwargs=dict(net_arch=[32, 32]),
)


def filled(device: str, cls: type[MPAC] = MPAC, **kwargs) -> MPAC:
    model = cls("MlpPolicy", SafePointMassEnv(), seed=0, device=device, **{**SMALL, **kwargs})
    model.set_logger(configure(None, []))
    model.learn(150)  # fills the buffer with random actions (learning_starts): no update, no forward pass
    return model


def flat(model: MPAC) -> th.Tensor:
    return th.cat([p.detach().flatten().cpu() for p in model.policy.state_dict().values()])


class CpuInputs(TorchDispatchMode):
    """Records the ops, outside ``torch.optim``, that are handed a CPU tensor while the model is elsewhere."""

    def __init__(self) -> None:
        super().__init__()
        self.ops: list[str] = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
        leaves = tree_leaves((args, kwargs or {}))
        if any(isinstance(x, th.Tensor) and x.device.type == "cpu" for x in leaves):
            if not any("torch/optim/" in frame.filename for frame in traceback.extract_stack()):
                self.ops.append(func.__name__)
        return func(*args, **(kwargs or {}))


META_CONFIGS = {
    "mpac-crpo": (MPAC, dict(safety="crpo")),
    "mpac-lagrangian": (MPAC, dict(safety="lagrangian")),
    "mpac-unconstrained": (MPAC, dict(safety=None)),
    "mpac-fixed-weights": (MPAC, dict(weighting="fixed", robust=False)),
    "mpo": (MPO, {}),
    "crpo": (CRPO, {}),
    "vdsafe": (VDSafe, {}),
    "ramu": (RAMU, {}),
}


@pytest.mark.parametrize("name", list(META_CONFIGS))
def test_update_stays_on_a_device_that_holds_no_data(name):
    """
    On ``meta`` an update fails at any ``.item()``, ``bool(tensor)``, ``nonzero``, boolean mask or
    ``.cpu()``, and at any non-scalar CPU tensor it mixes in; and no op of the update outside the
    optimizers (Adam's step counters, which ``cuda_graph=True`` moves to the device) takes a CPU tensor,
    which under a CUDA graph would be a host copy or a number frozen into the graph.
    """
    cls, kwargs = META_CONFIGS[name]
    model = filled("meta", cls, **kwargs)
    data = model.replay_buffer.sample(32)
    assert data.observations.device.type == "meta"
    model._update(data, model._draw_noise(32))  # lazy optimizer state
    with CpuInputs() as mode:
        stats = model._update(data, model._draw_noise(32))
    # the statistics, then the divergence guard's per-head target minima and maxima
    n_stats = len(model._stat_names) + 2 * model.critic.n_heads
    assert stats.device.type == "meta" and stats.shape == (n_stats,)
    assert mode.ops == []
    # train() reads back once, at the end: the statistics for the logger (the step that fails here)
    with pytest.raises(NotImplementedError, match="meta tensor") as failure:
        model.train(2, 32)
    assert ".tolist()" in str(failure.traceback[1].statement)


def test_meta_device_checks_catch_cpu_tensors_and_host_reads_in_the_update():
    model = filled("meta")
    data = model.replay_buffer.sample(32)
    model._update(data, model._draw_noise(32))
    # A constant made without device= is seen (meta itself lets some such mixes through)
    higher_is_worse = model._higher_is_worse
    model._higher_is_worse = th.zeros(model.critic.n_heads, dtype=th.bool)
    with CpuInputs() as mode:
        model._update(data, model._draw_noise(32))
    assert mode.ops != []
    model._higher_is_worse = higher_is_worse
    # A value read back to the host inside the update fails
    twin_reduce = model._twin_reduce
    model._twin_reduce = lambda q: twin_reduce(q) if float(q.sum()) else q
    with pytest.raises(RuntimeError, match="cannot be called on meta tensors"):
        model._update(data, model._draw_noise(32))


def test_captured_step_rejects_non_cuda_inputs():
    step = CapturedStep(lambda x: x + 1)
    with pytest.raises(ValueError, match="input 0 is a cpu tensor"):
        step(th.zeros(2))
    with pytest.raises(ValueError, match="input 0 is float"):
        step(1.0)
    with pytest.raises(ValueError, match="warmup must be an integer >= 1"):
        CapturedStep(lambda x: x, warmup=0)


@needs_cuda
def test_captured_step_warms_up_captures_replays_and_recaptures():
    weight = th.zeros(3, device="cuda")

    def step(x: th.Tensor) -> th.Tensor:
        weight.add_(x)  # state changed in place, as an optimizer step does
        return weight.sum().reshape(1)

    captured = CapturedStep(step, warmup=2)
    outs = [captured(th.full((3,), float(i), device="cuda")) for i in range(1, 6)]
    # Every call ran exactly once on its own input: 3 * (1 + 2 + ... + k)
    assert [float(o) for o in outs] == [3.0, 9.0, 18.0, 30.0, 45.0]
    assert captured.n_eager == 2 and captured.n_replays == 3
    captured(th.ones(4, device="cuda")[:3].clone())  # same layout: replay
    assert captured.n_replays == 4
    captured(th.ones(2, 3, device="cuda"))  # new layout: warm-up again
    assert captured.graph is None and captured.n_eager == 1


@needs_cuda
@pytest.mark.parametrize("safety", ["crpo", "lagrangian"])
def test_update_does_not_synchronise_with_the_host(safety):
    model = filled("cuda", safety=safety)
    data = model.replay_buffer.sample(32)
    noise = model._draw_noise(32)
    model._update(data, model._draw_noise(32))  # lazy optimizer state
    th.cuda.synchronize()
    th.cuda.set_sync_debug_mode("error")
    try:
        model._update(data, noise)
    finally:
        th.cuda.set_sync_debug_mode("default")


@needs_cuda
def test_cuda_graph_updates_equal_eager_updates():
    eager = filled("cuda")
    graphed = filled("cuda", cuda_graph=True)
    th.testing.assert_close(flat(eager), flat(graphed))
    batches = [eager.replay_buffer.sample(32) for _ in range(7)]
    for index, batch in enumerate(batches):  # 3 eager warm-ups, the capture, 3 replays
        for model in (eager, graphed):
            model.replay_buffer.sample = lambda *args, _batch=batch, **kwargs: _batch
            th.manual_seed(index)
            model.train(1, 32)
        th.testing.assert_close(flat(graphed), flat(eager), rtol=1e-5, atol=1e-6)
        for key in ("train/critic_loss", "train/actor_loss", "train/temperature"):
            expected = eager.logger.name_to_value[key]
            assert graphed.logger.name_to_value[key] == pytest.approx(expected, rel=1e-5)
    captured = graphed._captured_update
    assert captured is not None and captured.n_eager == 3 and captured.n_replays == 4
    assert all(g["capturable"] for opt in graphed._optimizers() for g in opt.param_groups)


@needs_cuda
def test_cuda_graph_model_saves_loads_and_trains(tmp_path):
    model = filled("cuda", cuda_graph=True)
    model.learn(400, reset_num_timesteps=False)
    assert model._captured_update is not None and model._captured_update.n_replays > 0
    model.save(tmp_path / "graphed")
    loaded = MPAC.load(tmp_path / "graphed", env=SafePointMassEnv(), device="cuda")
    assert loaded.cuda_graph and loaded._captured_update.graph is None
    th.testing.assert_close(flat(loaded), flat(model))
    loaded.set_logger(configure(None, []))
    loaded.replay_buffer = model.replay_buffer
    loaded.train(5, 32)  # warms up and captures again on the loaded optimizer state
    # On the CPU the graph is refused with the way out named; without it the model trains there
    with pytest.raises(ValueError, match="custom_objects"):
        MPAC.load(tmp_path / "graphed", env=SafePointMassEnv(), device="cpu")
    cpu = MPAC.load(
        tmp_path / "graphed", env=SafePointMassEnv(), device="cpu", custom_objects={"cuda_graph": False}
    )
    assert not any(g["capturable"] for opt in cpu._optimizers() for g in opt.param_groups)


@needs_cuda
def test_gpu_update_equals_cpu_update():
    cpu, gpu = filled("cpu"), filled("cuda")  # same seed: same initial parameters (no update yet)
    th.testing.assert_close(flat(gpu), flat(cpu))
    data = cpu.replay_buffer.sample(32)
    noise = cpu._draw_noise(32)
    to_gpu = lambda values: type(values)(*(v.to("cuda") for v in values))  # noqa: E731
    stats_cpu = cpu._update(data, noise)
    stats_gpu = gpu._update(to_gpu(data), to_gpu(noise))
    th.testing.assert_close(stats_gpu.cpu(), stats_cpu, rtol=1e-4, atol=1e-5)
    th.testing.assert_close(flat(gpu), flat(cpu), rtol=1e-4, atol=1e-5)


@needs_cuda
def test_fused_cpu_kernels_are_refused_on_cuda():
    with pytest.raises(ValueError, match="fused_kernels=True runs CPU kernels, but the device is cuda"):
        MPAC("MlpPolicy", SafePointMassEnv(), device="cuda", policy_kwargs=dict(fused_kernels=True))


@needs_cuda
def test_an_eagerly_trained_model_continues_with_cuda_graph(tmp_path):
    eager = filled("cuda")
    eager.learn(300, reset_num_timesteps=False)  # optimizer state exists (dual Adam: step on the CPU)
    eager.save(tmp_path / "eager")
    graphed = MPAC.load(
        tmp_path / "eager", env=SafePointMassEnv(), device="cuda", custom_objects={"cuda_graph": True}
    )
    graphed.set_logger(configure(None, []))
    graphed.replay_buffer = eager.replay_buffer
    graphed.train(6, 32)
    assert graphed._captured_update.n_eager == 3 and graphed._captured_update.n_replays == 3
