"""scripts/sweep.py: a 2 x 1 x 1 grid end to end on the local backend, skipping, failures, Ray missing."""

from __future__ import annotations

import csv
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ENV = "CartpoleSwingup-RWRL"
TRAIN_ARGS = (
    "-n 200 --verbose 0 -params learning_starts:50 train_freq:100 gradient_steps:2 batch_size:32 "
    "buffer_size:1000 n_action_samples:4 'policy_kwargs:\"dict(net_arch=[16, 16])\"'"
)
EVAL_ARGS = "--levels 2 --episodes 1 --max-episode-steps 10"


def load_sweep():
    spec = importlib.util.spec_from_file_location("sweep_script", ROOT / "scripts" / "sweep.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses in the script look their module up
    spec.loader.exec_module(module)
    return module


def test_local_grid_end_to_end_failure_resume_and_skip(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sweep = load_sweep()
    argv = ["--algos", "mpac", "mpo", "--envs", ENV, "--seeds", "1", "-f", "logs", "-o", "results"]
    argv += ["--train-args", TRAIN_ARGS, "--eval-args", EVAL_ARGS, "--n-jobs", "2"]
    # mpo's evaluation will fail on a results file that is not a results CSV; mpac goes on
    (tmp_path / "results").mkdir()
    bad = tmp_path / "results" / f"mpo_{ENV}.csv"
    bad.write_text("something,else\n1,2\n")
    assert sweep.main(argv) == 1
    printed = capsys.readouterr().out
    assert (
        "2 jobs, 0 finished already, 2 to run (local)" in printed and "1 jobs succeeded, 1 failed" in printed
    )
    mpo_log = Path("logs") / "sweep_logs" / f"mpo_{ENV}_seed0.log"
    assert (
        f"FAILED (exit 2), see {mpo_log}" in printed and f"failed: mpo/{ENV}/seed 0: log {mpo_log}" in printed
    )
    log = (tmp_path / mpo_log).read_text()
    assert "is not a results CSV" in log and "job failed with exit code 2" in log
    assert "$ python scripts/train.py --algo mpo" in log

    bad.unlink()  # fixed: the rerun skips mpac, and for mpo only evaluates (its model is there)
    with pytest.warns(UserWarning, match="episodes were cut at 10 steps"):  # the sweep's quick episodes
        assert sweep.main([*argv, "--report", "report"]) == 0
    printed = capsys.readouterr().out
    assert f"[skip] mpac/{ENV}/seed 0" in printed and "1 jobs succeeded, 0 failed, 1 skipped" in printed
    assert (tmp_path / mpo_log).read_text().count("scripts/train.py") == 1
    for algo in ("mpac", "mpo"):
        (run,) = (tmp_path / "logs" / algo).glob(f"{ENV}_1_*")  # -uuid folders: no race between jobs
        assert (run / f"{ENV}.zip").is_file()
        with open(tmp_path / "results" / f"{algo}_{ENV}.csv") as f:
            rows = list(csv.DictReader(f))
        assert sorted(float(r["value"]) for r in rows) == [0.75, 1.0, 1.25] and {r["seed"] for r in rows} == {
            "0"
        }
    assert "| MPAC |" in printed and (tmp_path / "report" / "fig1_iqm.png").is_file()

    assert sweep.main(argv) == 0  # nothing left to do, nothing started
    printed = capsys.readouterr().out
    assert printed.count("[skip]") == 2 and "2 jobs, 2 finished already, 0 to run" in printed


def test_bad_input(tmp_path, capsys):
    sweep = load_sweep()
    assert sweep.main(["--algos", "mpacc", "--envs", ENV, "-f", str(tmp_path)]) == 2
    assert "Unknown algo(s) ['mpacc']" in capsys.readouterr().err
    assert sweep.main(["--algos", "mpo", "--envs", "Walker", "-f", str(tmp_path)]) == 2
    assert "Unknown env(s) ['Walker']" in capsys.readouterr().err
    assert sweep.main(["--algos", "mpo", "--envs", ENV, "--train-args", "--seed 3", "-f", str(tmp_path)]) == 2
    assert "--train-args must not set" in capsys.readouterr().err


def test_ray_backend_without_ray_is_a_clear_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if it were not installed
    sweep = load_sweep()
    argv = [
        "--algos",
        "mpo",
        "--envs",
        ENV,
        "--seeds",
        "1",
        "-f",
        str(tmp_path / "l"),
        "-o",
        str(tmp_path / "r"),
    ]
    assert sweep.main([*argv, "--backend", "ray"]) == 2
    assert "pip install 'sb3_mpac[ray]'" in capsys.readouterr().err
