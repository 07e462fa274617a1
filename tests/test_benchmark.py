"""scripts/benchmark.py's measuring pieces on a tiny model: the bound replays every counted product,
the interleaved rounds, the op count, and the argument checks (the timings themselves are not tested)."""

import sys

import pytest
import torch as th
from script_loader import load_script

from sb3_mpac.mpac import MPAC

benchmark = load_script("benchmark")


@pytest.fixture(scope="module")
def model():
    model = benchmark.make_mpac(MPAC, "SafePointMass-v0", "cpu", net_arch=[8, 8], batch_size=16)
    benchmark.fill_buffer(model, 40)
    return model


def test_bound_replays_exactly_the_counted_products(model):
    counted = benchmark.counted_flops(model)
    assert counted == benchmark.analytic_flops(model)["total"]
    bound = benchmark.hardware_bound(model, repeats=1)
    assert bound["bound_flops"] == counted
    assert bound["bound_s"] > 0 and bound["n_products"] >= bound["n_distinct_products"] > 5


def test_interleaved_rounds_give_one_fraction_each(model):
    result = benchmark.interleaved_fraction({"a": model}, rounds=3, seconds=0.3, repeats=1)["a"]
    assert len(result["rounds"]) == len(result["update_s"]) == len(result["bound_s"]) == 3
    rounds = zip(result["rounds"], result["update_s"], result["bound_s"], strict=True)
    for fraction, update_s, bound_s in rounds:
        assert fraction == pytest.approx(bound_s / update_s)
    for prefix in ("", "best_", "strict_"):
        assert result[f"{prefix}min"] <= result[f"{prefix}median"] <= result[f"{prefix}max"]
    # Best replays are never slower than median replays: strict <= like-for-like, round by round
    for strict, typical in zip(result["strict_rounds"], result["rounds"], strict=True):
        assert strict <= typical


def test_recorded_products_are_reused_not_recorded_again(model, monkeypatch):
    calls = benchmark.record_products(model)

    def record_again(_model):
        raise AssertionError("products recorded again")

    monkeypatch.setattr(benchmark, "record_products", record_again)
    assert benchmark.hardware_bound(model, repeats=1, calls=calls)["bound_flops"] > 0
    result = benchmark.interleaved_fraction({"a": model}, 1, 0.2, repeats=1, calls={"a": calls})["a"]
    assert len(result["rounds"]) == 1


def test_bound_statistics_best_never_exceeds_median(model):
    calls = benchmark.record_products(model)
    bound = benchmark.bound_statistics(calls, model.device, repeats=3)
    assert 0 < bound["best"] <= bound["median"]


def test_op_counter_leaves_views_out():
    counter = benchmark.OpCounter()
    x = th.ones(4, 4)
    with counter:
        y = (x.view(16) + 1).reshape(4, 4).t()  # one add, the rest are views
        y.sum()
    assert counter.n_ops == 2


def test_op_counter_leaves_profiler_markers_out():
    with benchmark.OpCounter() as counter, th.profiler.record_function("a range"):
        th.ones(3).exp()
    assert counter.n_ops == 2  # ones, exp


def test_ops_per_update_is_stable(model):
    assert benchmark.ops_per_update(model) == benchmark.ops_per_update(model) > 100


def test_gpu_path_ops_are_counted_on_meta_without_cpu_chunks():
    counts = {}
    for device in ("meta", "cpu"):
        model = benchmark.make_mpac(MPAC, "SafePointMass-v0", device, net_arch=[8, 8], batch_size=16)
        benchmark.fill_buffer(model, 40)
        whole = benchmark.ops_per_update(model)
        model.critic_target.max_chunk_rows = 16  # targets 48 rows, E-step 64 rows: chunks on a CPU
        counts[device] = (whole, benchmark.ops_per_update(model))
    assert counts["meta"][1] == counts["meta"][0]  # one call per evaluation, as on a GPU
    assert counts["cpu"][1] > counts["cpu"][0]


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--cuda-graph"], "--cuda-graph needs a CUDA --device, got 'cpu'"),
        (["--rounds", "0"], "--rounds must be a positive integer"),
        (["--seconds", "0"], "--seconds must be > 0"),
        (["--threads", "two"], "--threads must be 'auto' or a positive integer"),
    ],
)
def test_bad_arguments(monkeypatch, argv, match):
    monkeypatch.setattr(sys, "argv", ["benchmark.py", *argv])
    with pytest.raises(ValueError, match=match):
        benchmark.main()


def test_thread_benchmark_times_every_count_and_restores_the_threads():
    threads_benchmark = load_script("benchmark_threads")
    before = th.get_num_threads()
    ups = threads_benchmark.measure("MPO", "SafePointMass-v0", "2x64", [1, 2], rounds=2, seconds=0.05)
    assert sorted(ups) == [1, 2] and all(v > 0 for v in ups.values())
    assert th.get_num_threads() == before
