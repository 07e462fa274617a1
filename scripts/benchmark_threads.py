"""Which torch thread count trains MPAC fastest here? Updates/s at 1 and 2 (or --threads) threads.

For each network size (the CPU protocols' 2 x 64 and the paper's 3 x 256, batch 256, on a buffer of
random transitions) the thread counts are timed in alternating rounds, so that a change in the
machine's load hits all of them alike; the table gives the median updates/s of each and the ratio to
1 thread. The load average at the start is printed: run it once with the cores free and once while
other work keeps them busy (e.g. ``stress`` or another training run), since the answer differs.

    python scripts/benchmark_threads.py                       # MPAC and MPO, both sizes, ~2 minutes
    python scripts/benchmark_threads.py --algos MPAC --seconds 2 --rounds 2
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchmark import fill_buffer, make_mpac, time_updates  # noqa: E402

import sb3_mpac  # noqa: E402

SIZES = {"2x64": [64, 64], "3x256": [256, 256, 256]}


def measure(
    algo: str, env_id: str, size: str, threads: list[int], rounds: int, seconds: float
) -> dict[int, float]:
    """Median updates/s per thread count over ``rounds`` alternating rounds of ``seconds`` each."""
    model = make_mpac(getattr(sb3_mpac, algo), env_id, "cpu", net_arch=SIZES[size], batch_size=256)
    fill_buffer(model, 2_000)
    runs: dict[int, list[float]] = {n: [] for n in threads}
    before = th.get_num_threads()
    try:
        for _ in range(rounds):
            for n in threads:
                th.set_num_threads(n)
                runs[n].append(time_updates(model, seconds)["ups"])
    finally:
        th.set_num_threads(before)
    return {n: statistics.median(v) for n, v in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="WalkerWalk-RWRL")
    parser.add_argument("--algos", default="MPAC,MPO", help="comma-separated sb3_mpac classes")
    parser.add_argument("--sizes", default="2x64,3x256", help=f"comma-separated, of {', '.join(SIZES)}")
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=4.0, help="per thread count and round")
    args = parser.parse_args()
    threads = [int(n) for n in args.threads.split(",")]
    sizes = args.sizes.split(",")
    for size in sizes:
        if size not in SIZES:
            raise SystemExit(f"--sizes: unknown size {size!r}, valid: {', '.join(SIZES)}")
    load = os.getloadavg()[0]
    print(
        f"{args.env}, batch 256, torch {th.__version__}, {os.cpu_count()} CPUs, "
        f"load average {load:.2f} at start"
    )
    header = " | ".join(f"{n} thread{'s' * (n > 1)}" for n in threads)
    print(f"| algo | networks | {header} | best / 1 thread |")
    print("|---|---|" + "---|" * len(threads) + "---|")
    for algo in args.algos.split(","):
        for size in sizes:
            ups = measure(algo, args.env, size, threads, args.rounds, args.seconds)
            best = max(ups, key=ups.get)
            cells = " | ".join(f"{ups[n]:.1f}" for n in threads)
            print(f"| {algo} | {size} | {cells} | {best}: {ups[best] / ups[threads[0]]:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
