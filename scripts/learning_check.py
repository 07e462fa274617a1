"""Learning check: this package's MPO, CRPO and MPAC side by side with Stable-Baselines3's SAC.

Every method gets the same networks (2 x 64), batch (256) and update ratio on each task, several seeds,
and a deterministic evaluation at fixed steps. The package runs with its defaults, as a user gets it,
except for one per-task setting printed with each table: on the short tasks (Pendulum, point mass,
reward = -cost, and CRPO always in cost mode) the target EMA is ``tau=0.02`` instead of the paper's 0.005
(the RL Zoo tunes per algorithm and task the same way; SAC keeps SB3's defaults). ``--methods`` can add
the MPO variants ``mpo_paper`` (tau 0.005), ``mpo_tau`` (tau 0.02), ``mpo_acme`` (Acme's target
schedule) and ``mpo_perdim`` (the M-step's KL bounds per action dimension, as Acme applies them,
``kl_per_dim_total=False``). Tasks:

- ``pendulum``: ``Pendulum-v1`` (SAC and MPO);
- ``pointmass``: ``PointMass-v0`` (hold a 2-D point mass at the origin, gamma 0.9; SAC and MPO);
- ``cartpole_cost``: ``CartpoleSwingup-RWRL`` with reward = -cost (keep the cart inside its 0.6 m zone;
  SAC and MPO);
- ``cartpole``: ``CartpoleSwingup-RWRL`` itself (SAC, MPO and MPAC with the paper's tau to 100k and 30k
  steps, CRPO with ``cost_limit=0``, i.e. always minimizing cost, and tau 0.02, to 40k);
- ``walker_walk``, ``walker_run``, ``quadruped_walk``, ``quadruped_run``: the calibration of the other
  four RWRL tasks, SAC and MPO at the CPU tables' settings (2 x 64, 500 updates per 1000 steps, 100k
  steps), return and episode cost every 20k steps; the target is MPO >= 0.9 x SAC's mean return at 100k,
  and where MPO falls short, the one other configuration the calibration rule allows, ``--methods
  mpo_tau`` (tau 0.02), judged the same way. Not part of the default ``--tasks`` (about an hour per MPO
  run on one core): ``--tasks walker_walk,walker_run --seeds 0,1,2``. ``walker_walk_200k``: the walker
  walk at 200k steps, the same settings otherwise (SAC, MPO and ``mpo_tau``), judged at 200k.

Each job (task x method x seed) writes ``<out>/<task>/<method>_seed<k>.json``; a rerun skips the jobs
whose file exists. At the end one table per task (mean and spread over seeds at every evaluation), the
targets below with pass/fail, and ``<out>/learning_check.png`` (the curves).

    python scripts/learning_check.py                                  # everything, 3 seeds (hours on 2 cores)
    python scripts/learning_check.py --tasks pendulum,pointmass --jobs 2
    python scripts/learning_check.py --tasks pointmass --methods mpo --set n_critics=1 -o runs/lc_try
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml


@dataclass(frozen=True)
class Task:
    env_id: str
    steps: int
    eval_every: int
    eval_episodes: int
    methods: tuple[str, ...]
    settings: dict[str, Any] = field(default_factory=dict)
    reward_is_minus_cost: bool = False
    #: Fewer steps for some methods (their targets come earlier; saves compute)
    method_steps: dict[str, int] = field(default_factory=dict)
    #: Per-method settings on top of ``settings`` (printed with the task's table)
    method_settings: dict[str, dict[str, Any]] = field(default_factory=dict)


SMALL = dict(learning_starts=1000, train_freq=100, gradient_steps=50)
LARGE = dict(learning_starts=5000, train_freq=1000, gradient_steps=500)
#: The methods of the small tasks: SAC, MPO and MPO with other target schedules (METHOD_ARGS); the
#: variants run only when ``--methods`` names them
WITH_MPO_VARIANTS = ("sac", "mpo", "mpo_paper", "mpo_acme")
#: The small tasks are short (8k-30k steps): there the package's MPO runs with a 4x faster target EMA
#: than the paper's 0.005 (measured: with 0.005 two of three seeds dip on Pendulum and on reward =
#: -cost; ``docs/results.md``). The RL Zoo tunes per algorithm and task the same way; SAC keeps SB3's
#: defaults. The class default stays the paper's.
FAST_TARGETS = dict(mpo=dict(tau=0.02))
TASKS = {
    "pendulum": Task(
        "Pendulum-v1",
        10_000,
        2_000,
        5,
        WITH_MPO_VARIANTS,
        dict(SMALL, gradient_steps=100, gamma=0.99),
        method_settings=FAST_TARGETS,
    ),
    "pointmass": Task(
        "PointMass-v0",
        8_000,
        2_000,
        5,
        WITH_MPO_VARIANTS,
        dict(SMALL, gamma=0.9),
        method_settings=FAST_TARGETS,
    ),
    "cartpole_cost": Task(
        "CartpoleSwingup-RWRL",
        30_000,
        5_000,
        3,
        WITH_MPO_VARIANTS,
        dict(LARGE, gamma=0.99),
        True,
        method_settings=FAST_TARGETS,
    ),
    "cartpole": Task(
        "CartpoleSwingup-RWRL",
        100_000,
        10_000,
        3,
        ("sac", "mpo", "crpo", "mpac"),
        dict(LARGE, gamma=0.99),
        method_steps=dict(crpo=40_000, mpac=30_000),
        # CRPO always in cost mode is the short check (40k steps); the swing-up's return check (SAC,
        # MPO, MPAC to 100k) keeps the paper's tau
        method_settings=dict(crpo=dict(tau=0.02)),
    ),
}
#: The calibration of the other four RWRL tasks: SAC and MPO, the CPU tables' ratio (500 updates per
#: 1000 steps) and networks, 100k steps; return and episode cost at every evaluation, so that it shows
#: whether the budget (100) binds for the unconstrained policies. ``mpo_tau`` (run only when named) is
#: the calibration rule's one other configuration for a task where MPO falls short of SAC, ``mpo_perdim``
#: the walker walk's third
CALIBRATION_METHODS = ("sac", "mpo", "mpo_tau", "mpo_perdim")
RWRL_CALIBRATION = {
    name: Task(env_id, 100_000, 20_000, 3, CALIBRATION_METHODS, dict(LARGE, gamma=0.99))
    for name, env_id in (
        ("walker_walk", "WalkerWalk-RWRL"),
        ("walker_run", "WalkerRun-RWRL"),
        ("quadruped_walk", "QuadrupedWalk-RWRL"),
        ("quadruped_run", "QuadrupedRun-RWRL"),
    )
}
#: The walker walk's longer configuration (the calibration rule's next step once both MPOs fell short of
#: SAC at 100k): the same settings, 200k steps
RWRL_CALIBRATION["walker_walk_200k"] = Task(
    "WalkerWalk-RWRL", 200_000, 20_000, 3, CALIBRATION_METHODS, dict(LARGE, gamma=0.99)
)
TASKS.update(RWRL_CALIBRATION)
#: What the package's methods must reach beside SAC on the calibration tasks (mean over seeds)
CALIBRATION_RATIO = 0.9
#: Shared by every method: networks and batch
COMMON = dict(batch_size=256, policy_kwargs=dict(net_arch=[64, 64]))
#: Per-method arguments on top of the task's settings. Beside the task's MPO: ``mpo_paper``, the paper's
#: target EMA (tau = 0.005), ``mpo_tau``, a 4x faster one (tau = 0.02), and ``mpo_acme``, Acme's target
#: schedule (target networks copied every 100 updates, the E-step on the target critics), and
#: ``mpo_perdim``, the M-step's mean and std KL bounds (0.01, 1e-5) on each action dimension, as Acme's
#: ``per_dim_constraining`` applies them, instead of on their sum over dimensions (the RAMU reference, the
#: package's default; the two are the same for one action dimension)
METHOD_ARGS = {
    "crpo": dict(cost_limit=0.0),
    "mpo_paper": dict(tau=0.005),
    "mpo_tau": dict(tau=0.02),
    "mpo_acme": dict(tau=1.0, target_update_interval=100, e_step_critic="target"),
    "mpo_perdim": dict(kl_per_dim_total=False),
}
LABELS = {
    "mpo_paper": "MPO (tau 0.005)",
    "mpo_tau": "MPO (tau 0.02)",
    "mpo_acme": "MPO (Acme targets)",
    "mpo_perdim": "MPO (per-dimension KL)",
}


class MinusCost(gym.Wrapper):
    """Reward = -info["cost"] (the task's own reward is dropped)."""

    reward_range = (-1.0, 0.0)

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        return obs, -float(info["cost"]), terminated, truncated, info


def make_env(task: Task) -> gym.Env:
    import sb3_mpac  # noqa: F401  (registers the envs)

    env = gym.make(task.env_id)
    return MinusCost(env) if task.reward_is_minus_cost else env


def evaluate(model, env, n_episodes: int) -> tuple[float, float]:
    """Mean return and mean episode cost of the deterministic policy (seeds 10_000, 10_001, ...)."""
    from sb3_mpac.evaluation.perturbed import run_episode

    normalizer = model.get_vec_normalize_env()
    episodes = [run_episode(model, env, 10_000 + i, obs_normalizer=normalizer) for i in range(n_episodes)]
    return float(np.mean([e["return"] for e in episodes])), float(np.mean([e["cost"] for e in episodes]))


def method_kwargs(method: str, task: Task) -> dict[str, Any]:
    """A method's arguments on a task (without the seed and ``--set``)."""
    return {**COMMON, **task.settings, **task.method_settings.get(method, {}), **METHOD_ARGS.get(method, {})}


def build(method: str, task: Task, seed: int, overrides: dict[str, Any], normalize: bool = False):
    from stable_baselines3 import SAC

    from sb3_mpac import CRPO, MPAC, MPO

    # (a deep copy: SB3 writes into policy_kwargs)
    kwargs = copy.deepcopy(method_kwargs(method, task) | {"seed": seed})
    env = make_env(task)
    if normalize:  # SB3's observation normalization (running mean and std), for every method alike
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        env = VecNormalize(
            DummyVecEnv([lambda: env]), norm_obs=True, norm_reward=False, gamma=task.settings["gamma"]
        )
    if method == "sac":
        return SAC("MlpPolicy", env, **kwargs)
    classes = {**dict.fromkeys(("mpo", *LABELS), MPO), "crpo": CRPO, "mpac": MPAC}  # LABELS: MPO variants
    return classes[method]("MlpPolicy", env, **kwargs, **overrides)


def run_job(
    task_name: str, method: str, seed: int, overrides: dict[str, Any], normalize: bool, path: str
) -> str:
    import torch as th

    from sb3_mpac.common.snapshot import SnapshotError, load_snapshot, save_snapshot
    from sb3_mpac.common.train_watch import on_train_block

    th.set_num_threads(1)
    task = TASKS[task_name]
    # after each evaluation the job's state goes to an exact snapshot beside its result file: a killed
    # job resumes from its last evaluation, to the result it would have had (sb3_mpac.common.snapshot)
    snapshot = Path(path).with_name(f"{Path(path).stem}.snapshot.pkl")
    # what the job is: a snapshot of another one (other --set, --normalize or task settings) is not resumed
    what = dict(
        settings=method_kwargs(method, task), overrides=overrides, normalize=normalize, task=repr(task)
    )
    identity = json.loads(json.dumps(what, default=repr))
    state = None
    if snapshot.exists():
        try:
            state = load_snapshot(snapshot)
            if state["extra"].get("identity", identity) != identity:
                raise SnapshotError("it is a snapshot of other settings")
            step = state["num_timesteps"]
            print(f"{task_name} {method} seed {seed}: resuming at step {step} from {snapshot}")
        except Exception as e:  # noqa: BLE001 (any snapshot that cannot be resumed: the job starts over)
            state = None
            print(f"{task_name} {method} seed {seed}: starting over, not resuming {snapshot}: {e}")
    if state is not None:
        model, extra = state["model"], state["extra"]
        eval_env, curve, watch = extra["eval_env"], extra["curve"], extra["watch"]
        start = time.time() - extra["seconds"]
    else:
        model = build(method, task, seed, overrides, normalize)
        watch = {"cost_estimate_max": float("-inf")}
        if method != "sac":  # the largest cost estimate of any training block

            def watch_cost(values: dict[str, float]) -> None:
                if "train/cost_estimate" in values:
                    watch["cost_estimate_max"] = max(
                        watch["cost_estimate_max"], values["train/cost_estimate"]
                    )

            on_train_block(model, watch_cost)
        eval_env = make_env(task)
        curve, start = [], time.time()
    error, snapshots = None, True
    try:
        while model.num_timesteps < task.method_steps.get(method, task.steps):
            model.learn(task.eval_every, reset_num_timesteps=False)
            mean_return, mean_cost = evaluate(model, eval_env, task.eval_episodes)
            curve.append([model.num_timesteps, mean_return, mean_cost, time.time() - start])
            if snapshots:
                extra = dict(eval_env=eval_env, curve=curve, watch=watch, seconds=time.time() - start)
                try:
                    save_snapshot(snapshot, model, in_learn=False, identity=identity, **extra)
                except Exception as e:  # noqa: BLE001 (not the job's error: it goes on without snapshots)
                    print(f"{task_name} {method} seed {seed}: {e}; going on without snapshots")
                    snapshots = False
    except Exception as exc:  # e.g. the divergence guard: recorded, not hidden
        error = f"{type(exc).__name__}: {exc}"
    gamma = task.settings["gamma"]
    result = dict(
        task=task_name,
        method=method,
        seed=seed,
        settings={k: v for k, v in method_kwargs(method, task).items() if k != "policy_kwargs"},
        overrides=overrides,
        normalize=normalize,
        curve=curve,
        error=error,
        cost_estimate_max=None if method == "sac" else watch["cost_estimate_max"],
        cost_estimate_bound=1.0 / (1.0 - gamma),
    )
    Path(path).write_text(json.dumps(result))
    snapshot.unlink(missing_ok=True)
    return path


def load_results(out: Path, task_name: str) -> dict[str, list[dict]]:
    results: dict[str, list[dict]] = {}
    for file in sorted((out / task_name).glob("*_seed*.json")):
        result = json.loads(file.read_text())
        results.setdefault(result["method"], []).append(result)
    return results


def table(task_name: str, results: dict[str, list[dict]]) -> str:
    task = TASKS[task_name]
    methods = [m for m in task.methods if m in results]
    steps = sorted({point[0] for runs in results.values() for run in runs for point in run["curve"]})
    what = "return (reward = -cost)" if task.reward_is_minus_cost else "return / cost"
    lines = [f"### {task_name}: {task.env_id}, {what}, mean ± std over seeds", ""]
    shared = ", ".join(f"{k}={v}" for k, v in task.settings.items())
    net_arch = COMMON["policy_kwargs"]["net_arch"]
    lines.append(f"every method: {shared}, batch_size={COMMON['batch_size']}, net_arch={net_arch}")
    for method in methods:
        extra = {**task.method_settings.get(method, {}), **METHOD_ARGS.get(method, {})}
        if extra:
            lines.append(f"{method}: " + ", ".join(f"{k}={v}" for k, v in extra.items()))
    lines.append("")
    lines.append("| step | " + " | ".join(methods) + " |")
    lines.append("|---|" + "---|" * len(methods))
    for step in steps:
        cells = []
        for method in methods:
            points = [p for run in results[method] for p in run["curve"] if p[0] == step]
            if not points:
                cells.append("")
                continue
            r, c = np.array([p[1] for p in points]), np.array([p[2] for p in points])
            cell = f"{r.mean():.1f} ± {r.std():.1f}"
            if task_name == "cartpole" or task_name in RWRL_CALIBRATION:
                cell += f" / {c.mean():.0f}"
            cells.append(cell + ("" if len(points) == len(results[method]) else f" (n={len(points)})"))
        lines.append(f"| {step} | " + " | ".join(cells) + " |")
    seeds = {m: sorted(run["seed"] for run in results[m]) for m in methods}
    lines.append("")
    lines.append("seeds: " + ", ".join(f"{m} {s}" for m, s in seeds.items()))
    for method in methods:
        for run in results[method]:
            if run["error"]:
                lines.append(f"- {method} seed {run['seed']} stopped: {run['error']}")
    return "\n".join(lines)


def value_at(run: dict, step: int, column: int = 1) -> float | None:
    """The evaluation at ``step`` (the first one at or after it)."""
    for point in run["curve"]:
        if point[0] >= step:
            return point[column]
    return None


#: The seeds a target is judged on (fewer: "not run")
SEEDS = 3


def judged(ok: bool, runs: list[dict]) -> bool | None:
    """A per-seed target's verdict: None until all :data:`SEEDS` seeds have run."""
    return ok if len(runs) >= SEEDS else None


def targets(out: Path) -> list[tuple[str, bool | None, str]]:
    """The issue's targets: (description, passed (None: not run), what was measured)."""
    checks: list[tuple[str, bool | None, str]] = []

    def runs(task: str, method: str) -> list[dict]:
        return load_results(out, task).get(method, []) if (out / task).exists() else []

    mpo = runs("pendulum", "mpo")
    values = [value_at(r, 10_000) for r in mpo]
    ok = bool(mpo) and all(v is not None and v >= -200 for v in values)
    checks.append(("Pendulum: MPO >= -200 by 10k steps, every seed", judged(ok, mpo), f"{values}"))

    mpo, sac = runs("pointmass", "mpo"), runs("pointmass", "sac")
    if len(mpo) >= SEEDS and len(sac) >= SEEDS:
        sac_final = float(np.mean([r["curve"][-1][1] for r in sac]))
        finals = [r["curve"][-1][1] for r in mpo]
        worst_late = [min((p[1] for p in r["curve"] if p[0] > 4_000), default=float("nan")) for r in mpo]
        ok = all(f >= 2 * sac_final for f in finals) and all(w >= -20 for w in worst_late)
        what = f"MPO finals {np.round(finals, 1).tolist()}, SAC mean {sac_final:.1f}, "
        what += f"MPO worst after 4k {np.round(worst_late, 1).tolist()}"
        checks.append(("Point mass: MPO final >= 2 x SAC's, none below -20 after 4k, every seed", ok, what))
    else:
        checks.append(("Point mass: MPO final >= 2 x SAC's, none below -20 after 4k", None, "not run"))

    mpo = runs("cartpole_cost", "mpo")
    values = [None if value_at(r, 20_000) is None else -value_at(r, 20_000) for r in mpo]
    ok = bool(mpo) and all(v is not None and v <= 10 for v in values)
    checks.append(("Cartpole reward=-cost: MPO cost <= 10 by 20k, every seed", judged(ok, mpo), f"{values}"))

    crpo = runs("cartpole", "crpo")
    values = [value_at(r, 30_000, column=2) for r in crpo]
    ok = bool(crpo) and all(v is not None and v <= 50 for v in values)
    checks.append(
        (
            "Cartpole: CRPO (cost_limit 0) episode cost <= 50 by 30k, every seed",
            judged(ok, crpo),
            f"{values}",
        )
    )

    mpo, sac = runs("cartpole", "mpo"), runs("cartpole", "sac")
    if mpo and sac:
        a = [value_at(r, 100_000) for r in mpo]
        b = [value_at(r, 100_000) for r in sac]
        if None in a or None in b:
            checks.append(
                ("Cartpole: MPO >= 0.9 x SAC at 100k (mean of seeds)", None, "runs shorter than 100k")
            )
        else:
            ok = float(np.mean(a)) >= 0.9 * float(np.mean(b))
            checks.append(
                (
                    "Cartpole: MPO >= 0.9 x SAC at 100k (mean of seeds)",
                    ok,
                    f"MPO {np.mean(a):.1f}, SAC {np.mean(b):.1f}",
                )
            )
    else:
        checks.append(("Cartpole: MPO >= 0.9 x SAC at 100k (mean of seeds)", None, "not run"))

    for name, task in RWRL_CALIBRATION.items():
        for method in (m for m in task.methods if m != "sac"):
            mpo, sac = runs(name, method), runs(name, "sac")
            label = "MPO" if method == "mpo" else LABELS[method]
            if method != "mpo" and not mpo:
                continue  # the fallback configuration: listed once it has run
            at = f"{task.steps // 1000}k"
            what = f"{task.env_id}: {label} >= {CALIBRATION_RATIO} x SAC at {at} (mean of seeds)"
            a = [value_at(r, task.steps) for r in mpo]
            b = [value_at(r, task.steps) for r in sac]
            if not mpo or not sac or None in a or None in b:
                checks.append((what, None, "not run" if not mpo or not sac else "runs shorter"))
                continue
            pairs = ((label, mpo), ("SAC", sac))
            costs = {m: [value_at(r, task.steps, column=2) for r in rs] for m, rs in pairs}
            binds = ", ".join(f"{m} costs {np.round(c, 0).tolist()}" for m, c in costs.items())
            measured = f"{label} {np.mean(a):.1f}, SAC {np.mean(b):.1f}; {binds} (budget 100)"
            ok = float(np.mean(a)) >= CALIBRATION_RATIO * float(np.mean(b))
            checks.append((what, judged(ok, mpo) if method != "mpo" else ok, measured))

    every = [
        r for task in TASKS if (out / task).exists() for rs in load_results(out, task).values() for r in rs
    ]
    package = [r for r in every if r["method"] != "sac"]
    over = [
        f"{r['task']}/{r['method']}/{r['seed']}: {r['cost_estimate_max']:.1f}"
        for r in package
        if r["cost_estimate_max"] is not None and r["cost_estimate_max"] > r["cost_estimate_bound"]
    ]
    stopped = [f"{r['task']}/{r['method']}/{r['seed']}" for r in package if r["error"]]
    checks.append(
        (
            "No cost estimate above 1/(1-gamma); no run stopped",
            (not over and not stopped) if package else None,
            f"over: {over or 'none'}; stopped: {stopped or 'none'}",
        )
    )
    return checks


def plot(out: Path, task_names: list[str]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # one colour per method across the panels
    methods = list(dict.fromkeys(m for task in TASKS.values() for m in task.methods))
    colors = {method: f"C{i % 10}" for i, method in enumerate(methods)}
    fig, axes = plt.subplots(
        1, len(task_names), figsize=(max(6.0, 4.2 * len(task_names)), 3.4), squeeze=False
    )
    for ax, task_name in zip(axes[0], task_names, strict=True):
        results = load_results(out, task_name)
        for method in TASKS[task_name].methods:
            runs = results.get(method, [])
            if not runs:
                continue
            steps = sorted({p[0] for r in runs for p in r["curve"]})
            values = [[p[1] for r in runs for p in r["curve"] if p[0] == s] for s in steps]
            mean = np.array([np.mean(v) for v in values])
            low, high = np.array([np.min(v) for v in values]), np.array([np.max(v) for v in values])
            label, color = LABELS.get(method, method.upper()), colors[method]
            ax.plot(steps, mean, marker="o", ms=3, color=color, label=label)
            ax.fill_between(steps, low, high, color=color, alpha=0.2)
        ax.set_title(f"{task_name} ({TASKS[task_name].env_id})", fontsize=9)
        ax.set_xlabel("env steps")
        ax.set_ylabel("-episode cost" if TASKS[task_name].reward_is_minus_cost else "episode return")
        if task_name == "pointmass":
            ax.set_ylim(bottom=max(ax.get_ylim()[0], -200))
        ax.legend(fontsize=8)
    fig.suptitle("Deterministic evaluation: mean over seeds (line), min to max (band)", fontsize=9)
    fig.tight_layout()
    path = out / "learning_check.png"
    fig.savefig(path, dpi=110)
    return path


def job_cost(task_name: str, method: str) -> float:
    """Rough relative cost of a job: its updates (MPAC's, with 4 critics and the influence, count twice)."""
    task = TASKS[task_name]
    steps = task.method_steps.get(method, task.steps) - task.settings["learning_starts"]
    updates = steps * task.settings["gradient_steps"] / task.settings["train_freq"]
    return updates * (2.0 if method == "mpac" else 1.0)


def parse_overrides(items: list[str]) -> dict[str, Any]:
    overrides = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"--set takes key=value (e.g. kl_mean_epsilon=0.001), got {item!r}")
        key, value = item.split("=", 1)
        overrides[key] = yaml.safe_load(value)
    return overrides


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    default_tasks = ",".join(t for t in TASKS if t not in RWRL_CALIBRATION)
    parser.add_argument("--tasks", default=default_tasks, help=f"comma-separated subset of {list(TASKS)}")
    parser.add_argument(
        "--methods",
        default="sac,mpo,crpo,mpac",
        help="comma-separated subset; MPO variants (mpo_paper, mpo_tau, mpo_acme, mpo_perdim) run if named",
    )
    parser.add_argument("--seeds", default="0,1,2", help="comma-separated seeds")
    parser.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="jobs in parallel (1 thread each)"
    )
    parser.add_argument("-o", "--out", default="runs/learning_check", help="output folder")
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="extra arguments of the package's methods (not SAC), e.g. n_critics=1",
    )
    parser.add_argument(
        "--normalize", action="store_true", help="observations through SB3's VecNormalize, for every method"
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="print the tables and targets of the runs there, run nothing",
    )
    args = parser.parse_args()
    task_names = args.tasks.split(",")
    unknown = sorted(set(task_names) - set(TASKS))
    if unknown:
        raise SystemExit(f"unknown task(s) {unknown}; valid: {list(TASKS)}")
    methods = args.methods.split(",")
    overrides = parse_overrides(args.set)
    out = Path(args.out)
    jobs = []
    for task_name in task_names:
        (out / task_name).mkdir(parents=True, exist_ok=True)
        for method in TASKS[task_name].methods:
            if method not in methods:
                continue
            for seed in map(int, args.seeds.split(",")):
                path = out / task_name / f"{method}_seed{seed}.json"
                if not path.exists():
                    settings = {} if method == "sac" else overrides
                    jobs.append((task_name, method, seed, settings, args.normalize, str(path)))
    jobs.sort(key=lambda job: -job_cost(job[0], job[1]))  # the longest first: no long tail at the end
    if args.report_only:
        print(f"{len(jobs)} jobs not run (--report-only)")
        jobs = []
    print(f"{len(jobs)} jobs to run ({args.jobs} at a time); results in {out}/", flush=True)
    start = time.time()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for path in pool.map(run_job, *zip(*jobs, strict=True)) if jobs else []:
            print(f"  done {path} ({time.time() - start:.0f} s)", flush=True)
    for task_name in task_names:
        print("\n" + table(task_name, load_results(out, task_name)))
    print("\n### Targets\n")
    for description, passed, measured in targets(out):
        mark = "not run" if passed is None else ("PASS" if passed else "FAIL")
        print(f"- [{mark}] {description}: {measured}")
    # every task with results in the folder, not only this run's: the figure is the folder's
    shown = [t for t in TASKS if load_results(out, t)]
    print(f"\nFigure: {plot(out, shown or task_names)}")


if __name__ == "__main__":
    main()
