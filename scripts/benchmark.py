"""How fast is an MPAC update, and how close is it to what the hardware allows?

In ONE run on one machine and env (paper configuration: 3 x 256 networks, twin critics, m reward
heads + a cost head, n = 5 perturbed next states, N = 20 action samples, batch 256):

- MPAC gradient updates/s (``model.train`` on a filled buffer) at 1 and 2 torch threads; the faster
  thread count is kept for everything else (it depends on the shapes, so it is measured);
- env steps/s during ``learn`` (one update per env step as in the paper, ``train_freq`` scaled down);
- SB3 ``SAC("MlpPolicy")``, 3 x 256, same batch, env and threads: updates/s;
- FLOPs of one update counted by ``torch.utils.flop_counter.FlopCounterMode`` and by the analytic
  count of ``sb3_mpac.common.flops`` (they must agree);
- the hardware bound: every matrix product of one update is recorded (op, shapes, strides) and
  replayed alone on random data; the sum of the best replay times is the time the update's arithmetic
  needs at the throughput this machine reaches at exactly those shapes. Fraction of the bound =
  that time / the update's time (= FLOPs x updates/s / measured throughput). The headline fraction
  comes from ``--rounds`` alternating rounds of update timing and bound replay (median of the
  rounds' fractions, range printed), because on a shared machine both drift with the load; each
  round compares like statistics (median update vs. the products' median replays; also best vs.
  best, and the stricter best replays vs. median update). The throughput of the ensemble's
  (E, rows, 256) x (256, 256) products at rows = B, n B, N B (forward and both backward shapes) is
  printed as well;
- overhead outside the arithmetic = update time - bound time, in percent; and, separately, the
  fixed per-update cost of Python, dispatch and SB3 bookkeeping, measured as the time of the same
  update with 8-unit networks and batch 8 (all arithmetic negligible);
- a per-phase breakdown of one update from the ``record_function`` ranges in ``MPAC._update``, and
  the number of (non-view) ATen ops per update, about one kernel launch each on a GPU;
- each ablation (MPO, CRPO, VDSafe, RAMU): updates/s and FLOPs;
- on a CPU, MPAC with ``policy_kwargs fused_kernels=True`` (``sb3_mpac.common.cpu_kernels``):
  updates/s and its own interleaved fraction of the bound (its products are recorded again).

Prints a readable table and one JSON line (``--json-only``: the JSON line only).

    python scripts/benchmark.py                  # a few minutes
    python scripts/benchmark.py --seconds 2      # quick check, about 1-2 minutes
    python scripts/benchmark.py --compile        # also MPAC with the compiled target critic
    python scripts/benchmark.py --no-fused-kernels   # skip MPAC with the fused CPU kernels
    python scripts/benchmark.py --device cuda --cuda-graph   # on a GPU, eager and graph-captured
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from collections import Counter
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402
from stable_baselines3 import SAC  # noqa: E402
from stable_baselines3.common.logger import configure  # noqa: E402
from torch.utils._python_dispatch import TorchDispatchMode  # noqa: E402
from torch.utils.flop_counter import FlopCounterMode  # noqa: E402

import sb3_mpac  # noqa: E402,F401  (registers the env ids)
from sb3_mpac.common.flops import mpac_update_flops  # noqa: E402
from sb3_mpac.mpac import MPAC  # noqa: E402
from sb3_mpac.mpac.presets import CRPO, MPO, RAMU, VDSafe  # noqa: E402

ALGOS = {"mpac": MPAC, "mpo": MPO, "crpo": CRPO, "vdsafe": VDSafe, "ramu": RAMU}
PHASES = ("sample", "targets", "critic_step", "influence", "e_step", "safety", "m_step", "ema")
BATCH, WIDTHS = 256, [256, 256, 256]
MATMULS = {
    th.ops.aten.mm.default: "mm",
    th.ops.aten.addmm.default: "addmm",
    th.ops.aten.bmm.default: "bmm",
    th.ops.aten.baddbmm.default: "baddbmm",
    # out= variants (EnsembleCritic's no-grad path writes into reused buffers)
    th.ops.aten.mm.out: "mm",
    th.ops.aten.addmm.out: "addmm",
    th.ops.aten.bmm.out: "bmm",
    th.ops.aten.baddbmm.out: "baddbmm",
}


def sync(device: th.device) -> None:
    if device.type == "cuda":
        th.cuda.synchronize(device)


# ------------------------------------------------------------------------------------ models


def fill_buffer(model: Any, n_steps: int, seed: int = 0) -> float:
    """Step the model's VecEnv with uniform random actions, adding every transition; returns steps/s."""
    env, buffer = model.env, model.replay_buffer
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    obs = env.reset()
    start = time.perf_counter()
    for _ in range(n_steps):
        scaled = rng.uniform(-1.0, 1.0, size=(env.num_envs, *env.action_space.shape)).astype(np.float32)
        new_obs, rewards, dones, infos = env.step(low + 0.5 * (scaled + 1.0) * (high - low))
        next_obs = new_obs.copy()
        for index, done in enumerate(dones):
            if done and infos[index].get("terminal_observation") is not None:
                next_obs[index] = infos[index]["terminal_observation"]
        buffer.add(obs, next_obs, scaled, rewards, dones, infos)
        obs = new_obs
    return n_steps / (time.perf_counter() - start)


def make_mpac(cls: type[MPAC], env_id: str, device: str, **kwargs: Any) -> MPAC:
    policy_kwargs = dict(
        net_arch=kwargs.pop("net_arch", WIDTHS),
        compile_critic=kwargs.pop("compile", False),
        fused_kernels=kwargs.pop("fused_kernels", False),
    )
    kwargs.setdefault("cuda_graph", False)
    model = cls(
        "MlpPolicy",
        env_id,
        batch_size=kwargs.pop("batch_size", BATCH),
        buffer_size=20_000,
        learning_starts=0,
        policy_kwargs=policy_kwargs,
        seed=0,
        device=device,
        **kwargs,
    )
    model.set_logger(configure(None, []))
    return model


def make_sac(env_id: str, device: str) -> SAC:
    model = SAC(
        "MlpPolicy",
        env_id,
        batch_size=BATCH,
        buffer_size=20_000,
        learning_starts=0,
        policy_kwargs=dict(net_arch=WIDTHS),
        seed=0,
        device=device,
    )
    model.set_logger(configure(None, []))
    return model


def time_updates(model: Any, seconds: float, min_updates: int = 3) -> dict[str, float]:
    """Time single ``model.train(1)`` calls for about ``seconds``; median and best per-update time."""
    device = model.device
    model.train(1, model.batch_size)  # warm-up (allocations, lazy init)
    sync(device)
    times: list[float] = []
    budget_start = time.perf_counter()
    while len(times) < min_updates or time.perf_counter() - budget_start < seconds:
        start = time.perf_counter()
        model.train(1, model.batch_size)
        sync(device)
        times.append(time.perf_counter() - start)
    median = statistics.median(times)
    return {
        "ups": 1.0 / median,
        "ups_best": 1.0 / min(times),
        "s_per_update": median,
        "s_best": min(times),
        "n": len(times),
    }


# ------------------------------------------------------------------------------ FLOPs, bound


def counted_flops(model: Any) -> int:
    with FlopCounterMode(display=False) as counter:
        model.train(1, model.batch_size)
    return int(counter.get_total_flops())


def analytic_flops(model: MPAC) -> dict[str, int]:
    policy = model.policy
    return mpac_update_flops(
        obs_dim=int(np.prod(model.observation_space.shape)),
        action_dim=int(np.prod(model.action_space.shape)),
        n_reward_heads=len(model.component_risks),
        n_critics=model.n_critics,
        critic_widths=policy.critic_arch,
        actor_widths=policy.actor_arch,
        batch_size=model.batch_size,
        n_perturbations=model.n_perturbations,
        n_action_samples=model.n_action_samples,
        robust=model.robust,
        influence=model.weighting == "influence",
    )


def _layout(value: Any, args: tuple = ()) -> tuple:
    """A recorded argument: ("T", shape, strides), ("A", i) for the same tensor as ``args[i]``, ("S", x)."""
    if not isinstance(value, th.Tensor):
        return ("S", value)
    for index, arg in enumerate(args):
        if arg is value:  # e.g. baddbmm(h, x, w, out=h): replayed in place as well
            return ("A", index)
    return ("T", tuple(value.shape), tuple(value.stride()))


class MatmulRecorder(TorchDispatchMode):
    """
    Records every matrix product (op, shapes, strides, scalars; the ``out=`` tensor's layout or
    aliasing) that runs under it, backward included.
    """

    def __init__(self) -> None:
        super().__init__()
        self.calls: Counter = Counter()

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
        kwargs = kwargs or {}
        if func in MATMULS:
            signature = tuple(_layout(a) for a in args)
            recorded = tuple(sorted((key, _layout(value, args)) for key, value in kwargs.items()))
            self.calls[(func, signature, recorded)] += 1
        return func(*args, **kwargs)


class OpCounter(TorchDispatchMode):
    """
    Counts the ATen ops that run under it, left out those without a kernel of their own: views and
    the profiler's ``record_function`` markers.
    """

    def __init__(self) -> None:
        super().__init__()
        self.n_ops = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):  # noqa: ANN001
        if not func.is_view and not func.__name__.startswith("_record_function"):
            self.n_ops += 1
        return func(*args, **(kwargs or {}))


def ops_per_update(model: Any) -> int:
    """
    ATen ops of one update (sample, noise, update; without the logger's copy of the statistics), as
    counted by :class:`OpCounter`: on a GPU about one kernel launch each (what a CUDA graph saves).
    Also on the ``meta`` device, where the update takes the GPU's path at no cost.
    """
    if isinstance(model, MPAC):
        batch = model.batch_size
        model._update(model.replay_buffer.sample(batch), model._draw_noise(batch))  # lazy state
        with OpCounter() as counter:
            model._update(model.replay_buffer.sample(batch), model._draw_noise(batch))
        return counter.n_ops
    with OpCounter() as counter:
        model.train(1, model.batch_size)
    return counter.n_ops


def accelerator_ops_per_update(env_id: str, fill: int) -> int:
    """
    :func:`ops_per_update` of MPAC on the ``meta`` device: a GPU's path (one call per network
    evaluation, no CPU kernels), counted without a GPU. An upper bound: meta runs fused Adam as its
    per-tensor ops (one kernel per optimizer step on a GPU).
    """
    model = make_mpac(MPAC, env_id, "meta")
    fill_buffer(model, fill)
    return ops_per_update(model)


def matmul_flops(func: Any, signature: tuple) -> int:
    shapes = [s[1] for s in signature if s[0] == "T"]
    a, b = shapes[-2], shapes[-1]  # (bias,) a, b
    if MATMULS[func] in ("mm", "addmm"):
        return 2 * a[0] * a[1] * b[1]
    return 2 * a[0] * a[1] * a[2] * b[2]


def replay_seconds(func: Any, signature: tuple, kwargs: tuple, device: th.device, repeats: int) -> float:
    """Best time of one recorded product, replayed alone on random data of the same layout."""
    return min(replay_times(func, signature, kwargs, device, repeats))


def replay_times(func: Any, signature: tuple, kwargs: tuple, device: th.device, repeats: int) -> list[float]:
    """``repeats`` times of one recorded product, replayed alone on random data of the same layout."""

    def rebuild(kind: str, *rest: Any) -> Any:
        if kind == "T":
            shape, stride = rest
            # Same layout as recorded, broadcast (stride-0) dimensions included
            storage = 1 + sum((size - 1) * step for size, step in zip(shape, stride, strict=True))
            return th.as_strided(th.randn(storage, device=device), shape, stride)
        if kind == "A":
            return args[rest[0]]
        return rest[0]

    args = [rebuild(*recorded) for recorded in signature]
    kw = {key: rebuild(*recorded) for key, recorded in kwargs}
    times = []
    with th.no_grad():
        func(*args, **kw)
        sync(device)
        for _ in range(repeats):
            start = time.perf_counter()
            func(*args, **kw)
            sync(device)
            times.append(time.perf_counter() - start)
    return times


def record_products(model: MPAC) -> Counter:
    """Every matrix product of one ``model.train(1)`` call: ``{(op, arguments, kwargs): count}``."""
    recorder = MatmulRecorder()
    with recorder:
        model.train(1, model.batch_size)
    return recorder.calls


def bound_statistics(calls: Counter, device: th.device, repeats: int) -> dict[str, float]:
    """The recorded products' time from ``repeats`` replays each: sums of the best and of the median times."""
    best = median = 0.0
    for (func, signature, kwargs), count in calls.items():
        times = replay_times(func, signature, kwargs, device, repeats)
        best += count * min(times)
        median += count * statistics.median(times)
    return {"best": best, "median": median}


def hardware_bound(model: MPAC, repeats: int, calls: Counter | None = None) -> dict[str, Any]:
    """
    Time of the model's matrix products (``calls`` from :func:`record_products`, recorded here if not
    given) at this machine's throughput: the sum of their best replay times, and the FLOPs replayed.
    """
    calls = record_products(model) if calls is None else calls
    total_flops = sum(count * matmul_flops(func, signature) for (func, signature, _), count in calls.items())
    total_seconds = bound_statistics(calls, model.device, repeats)["best"]
    return {
        "bound_s": total_seconds,
        "bound_flops": total_flops,
        "throughput_gflops": total_flops / total_seconds / 1e9,
        "n_distinct_products": len(calls),
        "n_products": sum(calls.values()),
    }


def interleaved_fraction(
    models: dict[str, MPAC],
    rounds: int,
    seconds: float,
    repeats: int,
    calls: dict[str, Counter] | None = None,
) -> dict[str, dict[str, Any]]:
    """
    Fraction of the bound of each model, measured in ``rounds`` alternating rounds: each round times
    every model's updates for ``seconds / rounds`` and then replays that model's products ``repeats``
    times each. On a shared machine both numbers drift with the load, and within a round they drift
    together, so the median over rounds is far steadier than one bound measured minutes away from the
    update timing; models timed in the same rounds are compared under the same conditions.

    A round's fraction compares like statistics: the median update with the sum of the products'
    median replay times (the headline, ``rounds``), and the best update with the best replays
    (``best``). ``strict`` compares the median update with the best replays (what a single quiet
    moment of the matmul library could do against a typical update): lower whenever the host is noisy.
    ``calls`` holds products already recorded (:func:`record_products`) by model name; the other
    models' are recorded here.
    """
    given = calls or {}
    calls = {name: given[name] if name in given else record_products(model) for name, model in models.items()}
    out: dict[str, dict[str, Any]] = {}
    for name in models:
        out[name] = {key: [] for key in ("rounds", "best_rounds", "strict_rounds", "update_s", "bound_s")}
    for _ in range(rounds):
        for name, model in models.items():
            timing = time_updates(model, seconds / rounds)
            bound = bound_statistics(calls[name], model.device, repeats)
            entry = out[name]
            entry["update_s"].append(timing["s_per_update"])
            entry["bound_s"].append(bound["median"])
            entry["rounds"].append(bound["median"] / timing["s_per_update"])
            entry["best_rounds"].append(bound["best"] / timing["s_best"])
            entry["strict_rounds"].append(bound["best"] / timing["s_per_update"])
    for entry in out.values():
        for prefix, key in (("", "rounds"), ("best_", "best_rounds"), ("strict_", "strict_rounds")):
            values = entry[key]
            entry[f"{prefix}median"] = statistics.median(values)
            entry[f"{prefix}min"], entry[f"{prefix}max"] = min(values), max(values)
        entry["median_update_s"] = statistics.median(entry["update_s"])
    return out


def ensemble_shape_throughput(
    members: int, rows_list: dict[str, int], device: th.device, repeats: int
) -> dict[str, float]:
    """GFLOP/s of (E, rows, 256) x (256, 256) products: forward, input-gradient and weight-gradient shapes."""
    width = WIDTHS[0]
    out = {}
    for label, rows in rows_list.items():
        x = th.randn(members, rows, width, device=device)
        w = th.randn(members, width, width, device=device)
        flops = 2 * members * rows * width * width
        cases = {
            "fwd": (x, w),  # x @ W
            "bwd_input": (x, w.transpose(1, 2)),  # dY @ W^T
            "bwd_weight": (x.transpose(1, 2), x),  # X^T @ dY
        }
        for kind, (a, b) in cases.items():
            signature = tuple(("T", tuple(t.shape), tuple(t.stride())) for t in (a, b))
            seconds = replay_seconds(th.ops.aten.bmm.default, signature, (), device, repeats)
            out[f"{label}={rows}/{kind}"] = flops / seconds / 1e9
    return out


# ------------------------------------------------------------------------------ phases, learn


def phase_breakdown(model: MPAC, n_updates: int) -> dict[str, float]:
    """Mean seconds per update of each ``record_function`` range of ``MPAC._update`` (CPU time)."""
    activities = [th.profiler.ProfilerActivity.CPU]
    if model.device.type == "cuda":
        activities.append(th.profiler.ProfilerActivity.CUDA)
    with th.profiler.profile(activities=activities) as prof:
        for _ in range(n_updates):
            model.train(1, model.batch_size)
        sync(model.device)
    phases = dict.fromkeys(PHASES, 0.0)
    for event in prof.key_averages():
        name = event.key
        if name.startswith("mpac/") and name[5:] in phases:
            phases[name[5:]] += event.cpu_time_total / 1e6 / n_updates
    return phases


def learn_steps_per_second(
    cls: type[MPAC], env_id: str, device: str, updates_per_s: float, seconds: float
) -> dict[str, float]:
    """Env steps/s during ``learn`` with one update per env step (Table 2's shape, rollouts scaled down)."""
    rollout = max(4, int(updates_per_s * seconds / 2))
    # Collection phase: whole rollouts, so that its last rollout does not already train
    starts = rollout * -(-BATCH // rollout)
    model = cls(
        "MlpPolicy",
        env_id,
        batch_size=BATCH,
        buffer_size=20_000,
        learning_starts=starts,
        train_freq=rollout,
        gradient_steps=-1,
        policy_kwargs=dict(net_arch=WIDTHS),
        seed=0,
        device=device,
    )
    model.set_logger(configure(None, []))
    start = time.perf_counter()
    model.learn(starts)  # collection only (learning_starts)
    collect = starts / (time.perf_counter() - start)
    start = time.perf_counter()
    model.learn(2 * rollout, reset_num_timesteps=False)
    with_updates = 2 * rollout / (time.perf_counter() - start)
    return {"learn_steps_per_s": with_updates, "rollout_only_steps_per_s": collect, "rollout": rollout}


# ---------------------------------------------------------------------------------------- main


def choose_threads(model: MPAC, option: str, seconds: float) -> tuple[int, dict[str, float]]:
    if option != "auto":
        threads = int(option)
        th.set_num_threads(threads)
        return threads, {}
    measured = {}
    for threads in (1, 2):
        th.set_num_threads(threads)
        measured[str(threads)] = time_updates(model, seconds / 2)["ups"]
    best = max(measured, key=measured.get)
    th.set_num_threads(int(best))
    return int(best), measured


def run(args: argparse.Namespace) -> dict[str, Any]:
    device = th.device(args.device)
    algos = [a.strip().lower() for a in args.algos.split(",") if a.strip()]
    unknown = set(algos) - {*ALGOS, "sac"}
    if unknown:
        raise ValueError(f"--algos: unknown {sorted(unknown)}; valid: {sorted({*ALGOS, 'sac'})}")
    result: dict[str, Any] = {
        "env": args.env,
        "device": str(device),
        "machine": platform.processor() or platform.machine(),
        "torch": th.__version__,
        "batch": BATCH,
        "net_arch": WIDTHS,
    }
    fill = max(2 * BATCH, 1000)
    model = make_mpac(MPAC, args.env, args.device)
    result["env_steps_per_s_random"] = fill_buffer(model, fill)
    threads, by_threads = choose_threads(model, args.threads, args.seconds)
    result["threads"] = threads
    result["mpac_ups_by_threads"] = by_threads
    timing = time_updates(model, args.seconds)
    result["mpac_ups"], result["mpac_ups_best"] = timing["ups"], timing["ups_best"]
    result["mpac_config"] = dict(
        heads=model.critic.n_heads,
        n_critics=model.n_critics,
        n=model.n_perturbations,
        N=model.n_action_samples,
    )
    flops_counted = counted_flops(model)
    flops = analytic_flops(model)
    result["mpac_gflop_per_update"] = flops_counted / 1e9
    result["mpac_gflop_analytic"] = {k: v / 1e9 for k, v in flops.items()}
    result["flop_count_agrees"] = flops_counted == flops["total"]
    eager_calls = record_products(model)  # the same products for the one bound and the rounds
    bound = hardware_bound(model, args.repeats, calls=eager_calls)
    result["bound"] = bound
    # Every counted product must have been replayed (a missed op overload would inflate the fraction)
    result["bound_covers_count"] = bound["bound_flops"] == flops_counted
    update_s = timing["s_per_update"]
    result["fraction_of_bound"] = bound["bound_s"] / update_s
    result["fraction_of_bound_best"] = bound["bound_s"] * timing["ups_best"]
    result["overhead_outside_matmul_pct"] = 100.0 * (1.0 - bound["bound_s"] / update_s)
    compared = {"eager": model}
    if device.type == "cpu" and not args.no_fused_kernels:
        compared["fused"] = make_mpac(MPAC, args.env, args.device, fused_kernels=True)
        fill_buffer(compared["fused"], fill)
    inter = interleaved_fraction(compared, args.rounds, args.seconds, args.repeats, {"eager": eager_calls})
    result["interleaved"] = inter["eager"]
    if "fused" in inter:
        fused = inter["fused"]
        result["fused"] = {
            "ups": 1.0 / fused["median_update_s"],
            "speedup_over_eager": inter["eager"]["median_update_s"] / fused["median_update_s"],
            "interleaved": fused,
        }
        del compared["fused"]
    result["ops_per_update"] = ops_per_update(model)
    if device.type == "cpu":
        result["ops_per_update_gpu_path"] = accelerator_ops_per_update(args.env, fill)
    members = model.critic.n_members
    rows = {"B": BATCH, "nB": model.n_perturbations * BATCH, "NB": model.n_action_samples * BATCH}
    result["ensemble_gflops"] = ensemble_shape_throughput(members, rows, device, args.repeats)
    result["phases_s"] = phase_breakdown(model, n_updates=2)
    tiny = make_mpac(MPAC, args.env, args.device, net_arch=[8, 8, 8], batch_size=8)
    fill_buffer(tiny, 64)
    tiny_s = time_updates(tiny, min(1.0, args.seconds))["s_per_update"]
    result["fixed_overhead_s"] = tiny_s
    result["fixed_overhead_pct"] = 100.0 * tiny_s / update_s
    del model, tiny
    if args.cuda_graph:
        graphed = make_mpac(MPAC, args.env, args.device, cuda_graph=True)
        fill_buffer(graphed, fill)
        graphed.train(4, graphed.batch_size)  # 3 eager warm-ups and the capture
        graphed_timing = time_updates(graphed, args.seconds)
        result["mpac_cuda_graph_ups"] = graphed_timing["ups"]
        result["mpac_cuda_graph_ups_best"] = graphed_timing["ups_best"]
        result["fraction_of_bound_cuda_graph"] = bound["bound_s"] * graphed_timing["ups"]
        del graphed
    if args.compile:
        compiled = make_mpac(MPAC, args.env, args.device, compile=True)
        fill_buffer(compiled, fill)
        start = time.perf_counter()
        compiled.train(2, compiled.batch_size)
        result["compiled_warmup_s"] = time.perf_counter() - start
        compiled_timing = time_updates(compiled, args.seconds)
        result["mpac_compiled_ups"] = compiled_timing["ups"]
        result["fraction_of_bound_compiled"] = bound["bound_s"] * compiled_timing["ups"]
        del compiled
    if "sac" in algos:
        sac = make_sac(args.env, args.device)
        fill_buffer(sac, fill)
        sac_timing = time_updates(sac, args.seconds)
        result["sac_ups"] = sac_timing["ups"]
        result["sac_gflop_per_update"] = counted_flops(sac) / 1e9
        result["mpac_over_sac_time"] = sac_timing["ups"] / result["mpac_ups"]
        del sac
    result["learn"] = learn_steps_per_second(MPAC, args.env, args.device, result["mpac_ups"], args.seconds)
    result["ablations"] = {}
    for name in algos:
        if name in ("mpac", "sac"):
            continue
        ablation = make_mpac(ALGOS[name], args.env, args.device)
        fill_buffer(ablation, fill)
        ab_timing = time_updates(ablation, args.seconds / 2)
        result["ablations"][name] = {
            "ups": ab_timing["ups"],
            "gflop_per_update": counted_flops(ablation) / 1e9,
            "gflop_analytic": analytic_flops(ablation)["total"] / 1e9,
        }
        del ablation
    return result


def fraction_rows(label: str, inter: dict[str, Any]) -> list[str]:
    """The two table rows of an interleaved fraction (:func:`interleaved_fraction`)."""
    return [
        f"| **{label}, {len(inter['rounds'])} interleaved rounds** (median update vs. median replays: "
        f"median; range) | **{100 * inter['median']:.0f}%**; "
        f"{100 * inter['min']:.0f}-{100 * inter['max']:.0f}% |",
        f"| same, best update vs. best replays; strict: median update vs. best replays (medians) | "
        f"{100 * inter['best_median']:.0f}%; {100 * inter['strict_median']:.0f}% |",
    ]


def table(r: dict[str, Any]) -> str:
    by_threads = ", ".join(f"{k}: {v:.2f}" for k, v in r["mpac_ups_by_threads"].items())
    inter = r["interleaved"]
    lines = [
        f"env {r['env']}, device {r['device']} ({r['machine']}), torch {r['torch']}, threads {r['threads']} "
        f"(MPAC updates/s by threads: {by_threads or 'not measured'})",
        f"MPAC paper config: {r['mpac_config']}, batch {r['batch']}, nets {r['net_arch']}",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| MPAC updates/s (median; best) | {r['mpac_ups']:.2f}; {r['mpac_ups_best']:.2f} |",
    ]
    if "mpac_compiled_ups" in r:
        lines.append(
            f"| MPAC updates/s, compile_critic=True (compiling took {r['compiled_warmup_s']:.0f} s) | "
            f"{r['mpac_compiled_ups']:.2f} ({100 * r['fraction_of_bound_compiled']:.0f}% of the bound) |"
        )
    if "fused" in r:
        fused = r["fused"]
        lines += [
            f"| MPAC updates/s, policy_kwargs fused_kernels=True (median of the rounds) | {fused['ups']:.2f} "
            f"({fused['speedup_over_eager']:.2f}x eager in the same rounds) |",
            *fraction_rows("fraction of the bound, fused_kernels=True", fused["interleaved"]),
        ]
    if "mpac_cuda_graph_ups" in r:
        lines.append(
            f"| MPAC updates/s, cuda_graph=True (median; best) | {r['mpac_cuda_graph_ups']:.1f}; "
            f"{r['mpac_cuda_graph_ups_best']:.1f} "
            f"({100 * r['fraction_of_bound_cuda_graph']:.0f}% of the bound) |"
        )
    if "sac_ups" in r:
        lines.append(f"| SB3 SAC updates/s (3x256, same batch/threads) | {r['sac_ups']:.1f} |")
        lines.append(f"| SAC GFLOP/update | {r['sac_gflop_per_update']:.3f} |")
    lines += [
        f"| MPAC env steps/s in learn (1 update/step) | {r['learn']['learn_steps_per_s']:.2f} |",
        f"| env steps/s, rollouts only | {r['learn']['rollout_only_steps_per_s']:.0f} |",
        f"| MPAC GFLOP/update (counted; analytic agrees: {r['flop_count_agrees']}) | "
        f"{r['mpac_gflop_per_update']:.2f} |",
        f"| measured matmul throughput at MPAC's shapes (replayed FLOPs = counted: "
        f"{r['bound_covers_count']}) | {r['bound']['throughput_gflops']:.1f} GFLOP/s |",
        f"| arithmetic bound per update | {1e3 * r['bound']['bound_s']:.0f} ms |",
        f"| MPAC time per update | {1e3 / r['mpac_ups']:.0f} ms |",
        f"| fraction of the bound (one bound vs. the median update; vs. the best update) | "
        f"{100 * r['fraction_of_bound']:.0f}%; {100 * r['fraction_of_bound_best']:.0f}% |",
        *fraction_rows("fraction of the hardware bound", inter),
        f"| overhead outside matmuls (update - bound) | {r['overhead_outside_matmul_pct']:.0f}% |",
        f"| fixed overhead (Python, dispatch, SB3; 8-unit nets, batch 8) | "
        f"{1e3 * r['fixed_overhead_s']:.1f} ms = {r['fixed_overhead_pct']:.1f}% |",
        f"| ATen ops per update, views and profiler markers left out (about one GPU kernel launch "
        f"each) | {r['ops_per_update']} |",
    ]
    if "ops_per_update_gpu_path" in r:
        lines.append(
            "| same on a GPU's path (one call per network evaluation; counted on the meta device) | "
            f"{r['ops_per_update_gpu_path']} |"
        )
    lines += [
        "",
        "| ensemble bmm shape (E, rows, 256) x (256, 256) | GFLOP/s |",
        "|---|---|",
    ]
    lines += [f"| {k} | {v:.1f} |" for k, v in r["ensemble_gflops"].items()]
    lines += ["", "| phase of one update | ms | share |", "|---|---|---|"]
    total = sum(r["phases_s"].values())
    for name, seconds in r["phases_s"].items():
        share = seconds / total if total else 0.0
        lines.append(f"| {name} | {1e3 * seconds:.1f} | {100 * share:.0f}% |")
    analytic = r["mpac_gflop_analytic"]
    lines.append("")
    lines.append("GFLOP per phase (analytic): " + ", ".join(f"{k} {v:.2f}" for k, v in analytic.items()))
    if r["ablations"]:
        lines += ["", "| algorithm | updates/s | GFLOP/update (counted / analytic) |", "|---|---|---|"]
        rows = [("MPAC", r["mpac_ups"], r["mpac_gflop_per_update"], analytic["total"])]
        rows += [
            (ALGOS[name].__name__, ab["ups"], ab["gflop_per_update"], ab["gflop_analytic"])
            for name, ab in r["ablations"].items()
        ]
        lines += [
            f"| {name} | {ups:.2f} | {counted:.2f} / {exact:.2f} |" for name, ups, counted, exact in rows
        ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", default="cpu", help="torch device (cpu, cuda, ...)")
    parser.add_argument("--env", default="WalkerWalk-RWRL", help="gymnasium env id")
    parser.add_argument("--seconds", type=float, default=10.0, help="seconds per timed measurement")
    parser.add_argument(
        "--threads", default="auto", help="torch threads, or 'auto' (measure 1 and 2, keep the faster)"
    )
    parser.add_argument("--algos", default="mpac,sac,mpo,crpo,vdsafe,ramu", help="comma-separated subset")
    parser.add_argument("--repeats", type=int, default=5, help="replays of each product for the bound")
    parser.add_argument(
        "--rounds", type=int, default=5, help="alternating rounds of update timing and bound replay"
    )
    parser.add_argument("--json-only", action="store_true", help="print only the JSON line")
    parser.add_argument(
        "--compile", action="store_true", help="also time MPAC with policy_kwargs compile_critic=True"
    )
    parser.add_argument(
        "--cuda-graph", action="store_true", help="also time MPAC with cuda_graph=True (CUDA devices only)"
    )
    parser.add_argument(
        "--no-fused-kernels",
        action="store_true",
        help="on a CPU, skip timing MPAC with policy_kwargs fused_kernels=True",
    )
    args = parser.parse_args()
    if args.seconds <= 0:
        raise ValueError(f"--seconds must be > 0, got {args.seconds}")
    if args.cuda_graph and not args.device.startswith("cuda"):
        raise ValueError(f"--cuda-graph needs a CUDA --device, got {args.device!r}")
    for name in ("repeats", "rounds"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name} must be a positive integer, got {getattr(args, name)}")
    if args.threads != "auto" and not (args.threads.isdigit() and int(args.threads) >= 1):
        raise ValueError(f"--threads must be 'auto' or a positive integer, got {args.threads!r}")
    result = run(args)
    if not args.json_only:
        print(table(result))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
