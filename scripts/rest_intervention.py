"""What holds MPAC at the rest: change one thing in a model that is already there, and see if it leaves.

The screens of ``docs/rest_trap.md`` start every configuration from scratch, so a configuration that
"avoids" the rest may only have taken another path. This diagnostic separates *falling into* the rest
from *being held* there. It trains one base run of a protocol's job (by default the candidate protocol's
``mpac_candidate`` on seed 22, the run that came to rest at 40k steps) to ``--base-steps`` through the
same ``scripts/train.py`` command the protocol runs, with its replay buffer, then continues that
model, for ``--steps`` more, once per *arm*: with its own settings unchanged (the control) and with one
setting changed (``MPAC.load(..., **overrides)``; the buffer, the critics, the duals and the step
count carry over). Every ``--eval-every`` steps it evaluates the deterministic policy (3 nominal
episodes: return and cost) and records what the policy step saw (the Lagrange multiplier, the cost
estimate, the weights phi, the policy's std).

    python scripts/rest_intervention.py -o results/cpu_rest_intervention --jobs 2
    python scripts/rest_intervention.py -o results/cpu_rest_intervention --arms control,nonrobust

The base run's evaluations are checked against ``--expect`` (the protocol's own job log: the same
command must give the same curve; a mismatch is reported, not hidden). Each arm writes
``<out>/<arm>.json``; a rerun skips arms whose file exists. At the end a Markdown table of every arm.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: name -> (what it tests, MPAC.load overrides)
ARMS: dict[str, tuple[str, dict[str, Any]]] = {
    "control": ("nothing changed", {}),
    "nonrobust": ("robust=False: plain TD targets, no perturbed next states", {"robust": False}),
    "per_component": ("e_step='per_component': one KL-bounded E-step per head", {"e_step": "per_component"}),
    "task_only": (
        "weighting='fixed', fixed_weights=[0, 0, 1]: the task head alone (the scalar objective)",
        {"weighting": "fixed", "fixed_weights": [0.0, 0.0, 1.0]},
    ),
    "fixed_equal": ("weighting='fixed': equal weights instead of influence", {"weighting": "fixed"}),
    "no_smooth": (
        "weighting='fixed', fixed_weights=[0.5, 0, 0.5]: the two upright heads, smooth_centered out",
        {"weighting": "fixed", "fixed_weights": [0.5, 0.0, 0.5]},
    ),
    "prefer_task": (
        "e_step='per_component', component_kl_epsilons=[0.01, 0.01, 0.1]: MO-MPO's preference for the task "
        "head (its KL bound 10x the other two heads')",
        {"e_step": "per_component", "component_kl_epsilons": [0.01, 0.01, 0.1]},
    ),
    "normalized": (
        "influence_normalize=True: influences divided by their sum (at the rest: weight off smooth_centered)",
        {"influence_normalize": True},
    ),
}


def base_paths(out: Path) -> tuple[Path, Path, Path]:
    folder = out / "base"
    run = folder / "mpac" / "CartpoleSwingup-RWRL_1"
    return folder, run / "CartpoleSwingup-RWRL.zip", run / "replay_buffer.pkl"


def train_base(protocol: str, label: str, seed: int, steps: int, out: Path) -> Path:
    """The protocol's ``train.py`` command for (label, seed), to ``steps``, saving the replay buffer."""
    sys.path.insert(0, str(ROOT))
    from sb3_mpac.protocol import load_protocol

    (job,) = [j for j in load_protocol(protocol).jobs() if j.label == label and j.seed == seed]
    folder, model, _ = base_paths(out)
    argv = job.train_argv(folder)
    argv[argv.index("-n") + 1] = str(steps)
    command = [sys.executable, str(ROOT / "scripts" / "train.py"), *argv, "--save-replay-buffer"]
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    print("$ " + " ".join(command), flush=True)
    with open(out / "base.log", "w") as log:
        subprocess.run(command, check=True, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    return model


def base_curve(out: Path) -> list[list[float]]:
    """The base run's evaluations (the Zoo's ``evaluations.npz``): step, mean return."""
    _, model, _ = base_paths(out)
    if not (model.parent / "evaluations.npz").exists():  # a base run shorter than one evaluation
        return []
    data = np.load(model.parent / "evaluations.npz")
    return [[int(t), float(r.mean())] for t, r in zip(data["timesteps"], data["results"], strict=True)]


def evaluate(model, n_episodes: int = 3) -> tuple[float, float]:
    """Mean return and cost of the deterministic policy, nominal env (seeds 10_000, 10_001, ...)."""
    import gymnasium as gym

    from sb3_mpac.evaluation.perturbed import run_episode

    env = gym.make("CartpoleSwingup-RWRL")
    episodes = [run_episode(model, env, 10_000 + i) for i in range(n_episodes)]
    return float(np.mean([e["return"] for e in episodes])), float(np.mean([e["cost"] for e in episodes]))


def run_arm(arm: str, out: str, steps: int, eval_every: int) -> str:
    import gymnasium as gym
    import torch as th

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac import MPAC
    from sb3_mpac.common.train_watch import on_train_block

    th.set_num_threads(1)
    _, model_path, buffer_path = base_paths(Path(out))
    overrides = ARMS[arm][1]
    env = gym.make("CartpoleSwingup-RWRL")
    model = MPAC.load(model_path, env=env, device="cpu", **overrides)
    model.load_replay_buffer(buffer_path)
    logged: dict[str, float] = {}
    on_train_block(model, logged.update)  # the values of the last training block
    start_step, start = model.num_timesteps, time.time()
    curve = [[start_step, *evaluate(model), {}]]
    while model.num_timesteps < start_step + steps:
        model.learn(eval_every, reset_num_timesteps=False)
        curve.append([model.num_timesteps, *evaluate(model), dict(logged)])
        print(f"  {arm} {curve[-1][:3]} ({time.time() - start:.0f} s)", flush=True)
    path = Path(out) / f"{arm}.json"
    path.write_text(json.dumps(dict(arm=arm, what=ARMS[arm][0], overrides=overrides, curve=curve)))
    return str(path)


def table(out: Path, arms: list[str]) -> str:
    lines = ["| arm | what changed | return / cost at each evaluation |", "|---|---|---|"]
    for arm in arms:
        path = out / f"{arm}.json"
        if not path.exists():
            continue
        result = json.loads(path.read_text())
        cells = ", ".join(f"{p[0] // 1000}k: {p[1]:.1f} / {p[2]:.0f}" for p in result["curve"])
        lines.append(f"| {arm} | {result['what']} | {cells} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("-o", "--out", default="runs/rest_intervention")
    parser.add_argument("--protocol", default="protocols/cpu_cartpole_candidate.yml")
    parser.add_argument("--label", default="mpac_candidate")
    parser.add_argument("--seed", type=int, default=22)
    parser.add_argument("--base-steps", type=int, default=50_000)
    parser.add_argument("--steps", type=int, default=20_000, help="steps of each arm after the base run")
    parser.add_argument("--eval-every", type=int, default=10_000)
    parser.add_argument(
        "--arms", default="control,nonrobust,per_component,task_only", help=f"of {list(ARMS)}"
    )
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--expect",
        default="0.9,142.5,20.9,1.5,0.3",
        help="the base run's evaluation returns every 10k in the protocol's own run (checked, +-0.5)",
    )
    args = parser.parse_args()
    arms = args.arms.split(",")
    unknown = sorted(set(arms) - set(ARMS))
    if unknown:
        raise SystemExit(f"unknown arm(s) {unknown}; valid: {list(ARMS)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _, model, _ = base_paths(out)
    if not model.exists():
        train_base(args.protocol, args.label, args.seed, args.base_steps, out)
    curve = base_curve(out)
    expected = [float(v) for v in args.expect.split(",")] if args.expect else []
    got = [r for _, r in curve]
    same = len(got) >= len(expected) and all(abs(a - b) <= 0.5 for a, b in zip(got, expected, strict=False))
    print(
        f"base run: {[[t, round(r, 1)] for t, r in curve]}; the protocol's own run: {expected}; "
        f"{'the same' if same else 'DIFFERENT'}",
        flush=True,
    )
    (out / "base.json").write_text(json.dumps(dict(curve=curve, expected=expected, same=same)))
    todo = [arm for arm in arms if not (out / f"{arm}.json").exists()]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        n = len(todo)
        for path in pool.map(run_arm, todo, [str(out)] * n, [args.steps] * n, [args.eval_every] * n):
            print(f"  done {path}", flush=True)
    print("\n" + table(out, arms))


if __name__ == "__main__":
    main()
