"""scripts/learning_check.py: which settings each method gets, as its tables print them."""

import json
import shutil
from pathlib import Path

import pytest
from script_loader import load_script

from sb3_mpac import CRPO, MPO

lc = load_script("learning_check")
PAPER_TAU = 0.005


@pytest.mark.parametrize("task", ["pendulum", "pointmass", "cartpole_cost"])
def test_the_short_tasks_run_mpo_with_the_faster_target_ema(task):
    assert lc.method_kwargs("mpo", lc.TASKS[task])["tau"] == 0.02
    assert lc.method_kwargs("mpo_paper", lc.TASKS[task])["tau"] == PAPER_TAU
    assert "tau" not in lc.method_kwargs("sac", lc.TASKS[task])  # SAC keeps SB3's default


def test_the_swing_up_keeps_the_paper_tau_and_crpo_always_in_cost_mode_the_faster_one():
    task = lc.TASKS["cartpole"]
    for method in ("mpo", "mpac", "sac"):
        assert "tau" not in lc.method_kwargs(method, task)
    crpo = lc.method_kwargs("crpo", task)
    assert crpo["tau"] == 0.02 and crpo["cost_limit"] == 0.0
    # the class defaults the swing-up's MPO and MPAC get are the paper's
    assert MPO("MlpPolicy", "Pendulum-v1", learning_starts=10).tau == PAPER_TAU


def test_built_models_get_the_printed_settings_and_the_table_prints_them(tmp_path):
    task = lc.TASKS["pointmass"]
    model = lc.build("mpo", task, seed=0, overrides={})
    assert isinstance(model, MPO) and model.tau == 0.02 and model.gamma == 0.9
    crpo = lc.build("crpo", lc.TASKS["cartpole"], seed=0, overrides={})
    assert isinstance(crpo, CRPO) and crpo.tau == 0.02
    (tmp_path / "pointmass").mkdir()
    run = dict(task="pointmass", method="mpo", seed=0, curve=[[2000, -5.0, 0.0, 1.0]], error=None)
    (tmp_path / "pointmass" / "mpo_seed0.json").write_text(json.dumps(run))
    text = lc.table("pointmass", lc.load_results(tmp_path, "pointmass"))
    assert "mpo: tau=0.02" in text and "| 2000 | -5.0 ± 0.0 |" in text


def test_longest_jobs_first():
    costs = {(t, m): lc.job_cost(t, m) for t in ("cartpole", "pointmass") for m in ("mpo", "mpac")}
    assert costs[("cartpole", "mpo")] > costs[("cartpole", "mpac")] > costs[("pointmass", "mpo")]


def test_report_only_prints_what_is_there_and_runs_nothing(tmp_path, monkeypatch, capsys):
    (tmp_path / "pendulum").mkdir()

    def write(seed: int, value: float) -> None:
        run = dict(task="pendulum", method="mpo", seed=seed, curve=[[10_000, value, 0.0, 1.0]], error=None)
        run |= dict(cost_estimate_max=0.0, cost_estimate_bound=100.0)
        (tmp_path / "pendulum" / f"mpo_seed{seed}.json").write_text(json.dumps(run))

    def report() -> str:
        argv = ["learning_check.py", "--tasks", "pendulum", "-o", str(tmp_path), "--report-only"]
        monkeypatch.setattr("sys.argv", argv)
        lc.main()
        return capsys.readouterr().out

    write(0, -150.0)
    text = report()
    assert "5 jobs not run (--report-only)" in text  # SAC seeds 0-2 and MPO seeds 1-2
    # a per-seed target is judged only once every seed has run
    assert "[not run] Pendulum: MPO >= -200 by 10k steps, every seed: [-150.0]" in text
    assert sorted(p.name for p in (tmp_path / "pendulum").iterdir()) == ["mpo_seed0.json"]
    write(1, -120.0)
    write(2, -250.0)
    assert "[FAIL] Pendulum: MPO >= -200 by 10k steps, every seed: [-150.0, -120.0, -250.0]" in report()
    write(2, -110.0)
    assert "[PASS] Pendulum" in report()


def test_the_calibrations_fallback_mpo_is_judged_beside_sac_once_its_seeds_have_run(tmp_path):
    (tmp_path / "walker_walk").mkdir()

    def write(method: str, seed: int, value: float) -> None:
        curve = [[100_000, value, 150.0, 1.0]]
        run = dict(task="walker_walk", method=method, seed=seed, curve=curve, error=None)
        run |= dict(cost_estimate_max=0.0, cost_estimate_bound=100.0)
        (tmp_path / "walker_walk" / f"{method}_seed{seed}.json").write_text(json.dumps(run))

    def verdicts() -> dict[str, bool | None]:
        return {
            what.split(":")[1].strip(): ok
            for what, ok, _ in lc.targets(tmp_path)
            if "WalkerWalk" in what and "at 100k" in what
        }

    for seed, (sac, mpo) in enumerate([(100.0, 300.0), (300.0, 100.0), (600.0, 200.0)]):
        write("sac", seed, sac)
        write("mpo", seed, mpo)
    assert verdicts() == {"MPO >= 0.9 x SAC at 100k (mean of seeds)": False}  # 200 < 0.9 x 333
    assert lc.method_kwargs("mpo_tau", lc.TASKS["walker_walk"])["tau"] == 0.02
    write("mpo_tau", 0, 400.0)
    tau = "MPO (tau 0.02) >= 0.9 x SAC at 100k (mean of seeds)"
    assert verdicts()[tau] is None  # one seed of three
    write("mpo_tau", 1, 300.0)
    write("mpo_tau", 2, 300.0)
    assert verdicts()[tau] is True  # 333 >= 0.9 x 333
    assert "mpo_tau" in lc.table("walker_walk", lc.load_results(tmp_path, "walker_walk"))
    # the per-dimension M-step bounds (Acme): judged on their own, once all three seeds ran
    assert lc.method_kwargs("mpo_perdim", lc.TASKS["walker_walk"])["kl_per_dim_total"] is False
    perdim = "MPO (per-dimension KL) >= 0.9 x SAC at 100k (mean of seeds)"
    assert perdim not in verdicts()  # listed once it has run
    for seed, value in enumerate([250.0, 250.0, 280.0]):
        write("mpo_perdim", seed, value)
    assert verdicts()[perdim] is False  # 260 < 0.9 x 333


def test_the_walker_walks_longer_configuration_is_judged_at_200k(tmp_path):
    (tmp_path / "walker_walk_200k").mkdir()
    task = lc.TASKS["walker_walk_200k"]
    shorter = lc.TASKS["walker_walk"]
    assert (task.env_id, task.steps, task.settings) == ("WalkerWalk-RWRL", 200_000, shorter.settings)

    def write(method: str, seed: int, at_100k: float, at_200k: float) -> None:
        curve = [[100_000, at_100k, 0.0, 1.0], [200_000, at_200k, 80.0, 2.0]]
        run = dict(task="walker_walk_200k", method=method, seed=seed, curve=curve, error=None)
        run |= dict(cost_estimate_max=0.0, cost_estimate_bound=100.0)
        (tmp_path / "walker_walk_200k" / f"{method}_seed{seed}.json").write_text(json.dumps(run))

    for seed in range(3):
        write("sac", seed, 500.0, 500.0)
        write("mpo", seed, 100.0, 460.0)  # short of SAC at 100k, within 0.9 x at 200k
    checks = {what: (ok, measured) for what, ok, measured in lc.targets(tmp_path) if "at 200k" in what}
    ok, measured = checks["WalkerWalk-RWRL: MPO >= 0.9 x SAC at 200k (mean of seeds)"]
    assert ok is True and "MPO 460.0, SAC 500.0" in measured and "[80.0, 80.0, 80.0]" in measured


@pytest.mark.parametrize("normalize", [False, True])  # with SB3's VecNormalize, stored whole
def test_a_killed_job_resumes_from_its_last_evaluation_to_the_uninterrupted_result(
    tmp_path, monkeypatch, capsys, normalize
):
    tiny = lc.Task(
        "SafePointMass-v0",
        600,
        200,
        1,
        ("mpo",),
        dict(learning_starts=100, train_freq=50, gradient_steps=2, gamma=0.9),
    )
    monkeypatch.setitem(lc.TASKS, "tiny", tiny)
    monkeypatch.setitem(lc.COMMON, "policy_kwargs", dict(net_arch=[8]))
    straight = json.loads(
        Path(lc.run_job("tiny", "crpo", 0, {}, normalize, str(tmp_path / "a.json"))).read_text()
    )
    evaluate, calls = lc.evaluate, []

    def killed_at_the_third(*args):  # a kill during the third evaluation (after two snapshots)
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return evaluate(*args)

    monkeypatch.setattr(lc, "evaluate", killed_at_the_third)
    with pytest.raises(KeyboardInterrupt):
        lc.run_job("tiny", "crpo", 0, {}, normalize, str(tmp_path / "b.json"))
    assert (tmp_path / "b.snapshot.pkl").exists() and not (tmp_path / "b.json").exists()
    monkeypatch.setattr(lc, "evaluate", evaluate)
    if not normalize:  # a snapshot of other settings (here --set max_grad_norm=10) is not resumed
        shutil.copy(tmp_path / "b.snapshot.pkl", tmp_path / "c.snapshot.pkl")
        lc.run_job("tiny", "crpo", 0, {"max_grad_norm": 10.0}, normalize, str(tmp_path / "c.json"))
        assert "starting over, not resuming" in capsys.readouterr().out
    resumed = json.loads(
        Path(lc.run_job("tiny", "crpo", 0, {}, normalize, str(tmp_path / "b.json"))).read_text()
    )
    assert [row[:3] for row in resumed["curve"]] == [row[:3] for row in straight["curve"]]
    assert len(straight["curve"]) == 3 and resumed["cost_estimate_max"] == straight["cost_estimate_max"]
    assert not (tmp_path / "b.snapshot.pkl").exists()  # removed with the result written
