"""scripts/reproduce.py, sb3_mpac.protocol and sb3_mpac.estimate: protocol checks, dry run, a 2-job
protocol end to end, resume after a kill mid-job, the Ray backend, and the committed report against the
committed CSVs."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from script_loader import load_script

import sb3_mpac.protocol as protocol_module
from sb3_mpac.estimate import count_updates, job_updates, measure_speed
from sb3_mpac.protocol import JOB_LOG_START, ProtocolError, load_protocol, parse_protocol, python_literal

ROOT = Path(__file__).resolve().parent.parent
ENV = "CartpoleSwingup-RWRL"
PAPER_TASKS = [
    "CartpoleSwingup-RWRL",
    "WalkerWalk-RWRL",
    "WalkerRun-RWRL",
    "QuadrupedWalk-RWRL",
    "QuadrupedRun-RWRL",
]
METHODS = ["mpo", "crpo", "dr", "vdsafe", "ramu", "mpac"]
#: two jobs (mpo and a variant of mpac), tiny networks, 200 steps, 3 values x 1 episode of 10 steps
TINY = {
    "name": "tiny",
    "tasks": [ENV],
    "methods": ["mpo"],
    "seeds": 1,
    "n_timesteps": 200,
    "shared": {
        "policy_kwargs": {"net_arch": [16, 16]},
        "batch_size": 32,
        "learning_starts": 50,
        "train_freq": 100,
        "gradient_steps": 2,
        "buffer_size": 1000,
        "n_action_samples": 4,
    },
    "variants": {"mpac_fixed": {"algo": "mpac", "hyperparams": {"weighting": "fixed"}}},
    "training": {"eval_freq": -1, "save_freq": -1, "verbose": 0, "device": "cpu"},
    "evaluation": {"levels": 2, "episodes": 1, "max_episode_steps": 10},
    "report": {"reps": 50},
}
#: a hang guard for the subprocess tests, not a speed check (a tiny job took 201 s on a loaded 2-core machine)
HANG_S = 900
#: the report's text files, compared byte for byte (the figures by name)
REPORT_TEXT_FILES = (
    "table1.md",
    "table1.csv",
    "ranks.csv",
    "report.md",
    "nominal.csv",
    "paper_comparison.md",
)
KEYS = ("mpo_CartpoleSwingup-RWRL_seed0", "mpac_fixed_CartpoleSwingup-RWRL_seed0")
pytestmark = pytest.mark.filterwarnings("ignore:These results' episodes were cut")


def write_protocol(path: Path, **changes) -> Path:
    path.write_text(yaml.safe_dump({**TINY, **changes}, sort_keys=False))
    return path


def read_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def check_job_rows(out: Path) -> None:
    """Each job's CSV holds each of the 3 grid values once, of that job only."""
    for key, label in zip(KEYS, ("mpo", "mpac_fixed"), strict=True):
        rows = read_rows(out / "episodes" / f"{key}.csv")
        assert sorted(float(r["value"]) for r in rows) == [0.75, 1.0, 1.25]
        assert {(r["algo"], r["env"], r["seed"], r["episode"], r["length"]) for r in rows} == {
            (label, ENV, "0", "0", "10")
        }


# --------------------------------------------------------------------------- the protocol format
def problems(data, tmp_path) -> str:
    with pytest.raises(ProtocolError) as info:
        parse_protocol(data, tmp_path / "p.yml")
    return str(info.value)


def test_protocol_errors_name_the_key_the_value_and_what_is_valid(tmp_path):
    message = problems({**TINY, "method": ["mpo"], "seeds": 0, "tasks": [ENV, "Walker"]}, tmp_path)
    assert f"{tmp_path / 'p.yml'}: 3 problem(s)" in message
    assert "method: unknown key; valid keys: name, description, tasks, methods" in message
    assert "seeds: a number of seeds must be >= 1, got 0" in message
    assert "tasks: unknown env id 'Walker'; the paper's tasks are CartpoleSwingup-RWRL" in message

    message = problems({**TINY, "methods": ["mpo", "sac"]}, tmp_path)
    assert "methods: unknown algo 'sac'; valid: mpo, crpo, dr, vdsafe, ramu, mpac, mpac_paper" in message
    message = problems({k: v for k, v in TINY.items() if k != "n_timesteps"}, tmp_path)
    assert "n_timesteps: missing (required keys: tasks, methods, seeds, n_timesteps)" in message

    shared = {"batch_sise": 64, "seed": 3, "learning_rate": "3e-4", "env_kwargs": {}}
    message = problems({**TINY, "shared": shared}, tmp_path)
    assert "shared.batch_sise: unknown hyperparameter; valid: arguments of sb3_mpac.MPAC" in message
    assert "batch_size" in message
    assert "shared.seed: not a hyperparameter here: set the protocol's seeds" in message
    assert (
        "shared.learning_rate: '3e-4' is a string (YAML reads 3e-4 as text)" in message
        and "0.0003" in message
    )
    assert "shared.env_kwargs: not a hyperparameter here" in message

    variants = {
        "mpo": {"algo": "mpo"},
        "Bad-Name": {"algo": "mpac"},
        "abl": {"algo": "mpacc", "hyperparams": {}},
        "abl2": {"algo": "mpac", "hyperparam": {"robust": False}, "seeds": [1, 1]},
    }
    message = problems({**TINY, "variants": variants}, tmp_path)
    assert "variants.mpo: the name 'mpo' is taken by a method" in message
    assert "variants.Bad-Name: a variant's name must be lower case letters, digits and _" in message
    valid = "mpo, crpo, dr, vdsafe, ramu, mpac, mpac_paper"
    assert f"variants.abl.algo: must be one of {valid}, got 'mpacc'" in message
    assert (
        "variants.abl2.hyperparam: unknown key; valid keys of a variant: algo, hyperparams, seeds" in message
    )
    assert "variants.abl2.seeds: seeds must be distinct, got [1, 1]" in message

    sections = {
        "training": {"eval_freq": 0, "gpu": True},
        "evaluation": {"levels": 0, "range": [1.0, 0.5]},
        "report": {"reference": "crpo"},
    }
    message = problems({**TINY, **sections}, tmp_path)
    assert "training.eval_freq: must be a positive integer, or -1 for none; got 0" in message
    assert "training.gpu: unknown key; valid keys of training: eval_freq, eval_episodes" in message
    assert "evaluation.levels: must be an integer >= 1, got 0" in message
    assert "evaluation: give both parameter and range, or neither" in message
    assert "report.reference: 'crpo' is not a method of the protocol" in message and "mpac_fixed" in message

    message = problems({**TINY, "tasks": ["PointMass-v0"]}, tmp_path)
    assert "task 'PointMass-v0' has no Table 4 test range" in message
    assert "give evaluation.parameter and evaluation.range" in message
    assert "must be a YAML mapping" in problems(["tasks"], tmp_path)

    with pytest.raises(ProtocolError, match="not found"):
        load_protocol(tmp_path / "missing.yml")
    (tmp_path / "bad.yml").write_text("tasks: [a\n")
    with pytest.raises(ProtocolError, match="is not valid YAML"):
        load_protocol(tmp_path / "bad.yml")


def test_a_variant_may_take_its_own_algos_name_when_that_algo_is_not_a_method(tmp_path):
    # the configured row of an algo (e.g. the recommended ``mpac`` beside ``mpac_paper``)
    data = {
        **TINY,
        "methods": ["mpo"],
        "variants": {"mpac": {"algo": "mpac", "hyperparams": {"robust": False}}},
    }
    methods = {m.label: m for m in parse_protocol(data, tmp_path / "p.yml").methods}
    assert methods["mpac"].algo == "mpac" and methods["mpac"].hyperparams == {"robust": False}
    # but not another algo's name, nor a name the methods list has
    message = problems({**TINY, "variants": {"crpo": {"algo": "mpo"}}}, tmp_path)
    assert (
        "variants.crpo: the name 'crpo' is an algo's: a variant of that name must have algo 'crpo'" in message
    )
    assert "(got 'mpo')" in message
    message = problems(
        {**TINY, "variants": {"mpo": {"algo": "mpo", "hyperparams": {"robust": True}}}}, tmp_path
    )
    assert "variants.mpo: the name 'mpo' is taken by a method" in message


def test_bad_protocol_on_the_command_line_is_exit_2_with_the_message(tmp_path, capsys):
    path = write_protocol(tmp_path / "p.yml", seeds="five")
    assert load_script("reproduce").main([str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "seeds: must be a number of seeds (5 means 0..4) or a list of seeds >= 0, got 'five'" in err


def test_hyperparameters_reach_the_zoo_as_python_literals():
    for value in ({"net_arch": [64, 64]}, "fixed", False, None, 3e-4, [1, "step"], {"a b": 1}, "it's"):
        assert eval(python_literal(value)) == value
    assert python_literal({"net_arch": [64, 64]}) == "dict(net_arch=[64, 64])"
    job = parse_protocol(TINY, "p.yml").jobs()[1]
    assert job.label == "mpac_fixed" and job.algo == "mpac"
    argv = job.train_argv("logs/x")
    assert argv[argv.index("-params") + 1 :] == [
        "policy_kwargs:dict(net_arch=[16, 16])",
        "batch_size:32",
        "learning_starts:50",
        "train_freq:100",
        "gradient_steps:2",
        "buffer_size:1000",
        "n_action_samples:4",
        'weighting:"fixed"',
    ]


def test_jobs_run_seed_by_seed_so_a_stopped_run_has_every_method_on_its_first_seeds():
    data = {**TINY, "methods": ["mpo", "crpo"], "seeds": [3, 1]}
    data["variants"] = {"mpac_fixed": {"algo": "mpac", "hyperparams": {"weighting": "fixed"}, "seeds": [1]}}
    order = [(job.seed, job.label) for job in parse_protocol(data, "p.yml").jobs()]
    assert order == [(3, "mpo"), (3, "crpo"), (1, "mpo"), (1, "crpo"), (1, "mpac_fixed")]


def test_methods_and_seeds_select_jobs_in_the_order_given_and_unknown_ones_are_refused():
    reproduce = load_script("reproduce")
    data = {**TINY, "methods": ["mpo", "crpo"], "seeds": [3, 1]}
    data["variants"] = {"mpac_fixed": {"algo": "mpac", "hyperparams": {"weighting": "fixed"}, "seeds": [1]}}
    jobs = parse_protocol(data, "p.yml").jobs()
    assert reproduce.select_jobs(jobs, None, None) == jobs

    def order(methods, seeds):
        return [(job.label, job.seed) for job in reproduce.select_jobs(jobs, methods, seeds)]

    assert order(["mpac_fixed", "crpo"], None) == [("mpac_fixed", 1), ("crpo", 3), ("crpo", 1)]
    assert order(None, [1]) == [("mpo", 1), ("crpo", 1), ("mpac_fixed", 1)]
    assert order(["mpo"], [3]) == [("mpo", 3)]
    with pytest.raises(ValueError, match="--methods mpac_fixed and --seeds 3 select no job of the protocol"):
        reproduce.select_jobs(jobs, ["mpac_fixed"], [3])
    with pytest.raises(ValueError, match="no method sac, ramu; it has mpo, crpo, mpac_fixed"):
        reproduce.select_jobs(jobs, ["mpo", "sac", "ramu"], None)
    with pytest.raises(ValueError, match="--seeds: the protocol has no seed 2; it has 1,3"):
        reproduce.select_jobs(jobs, None, [2])


def test_update_count_and_timing_of_the_real_update():
    # SB3: ceil(n / train_freq) rollouts, each followed by its updates once past learning_starts
    assert count_updates(100_000, 5000, 1000, 500) == 95 * 500
    assert count_updates(500_000, 10_000, 3000, -1) == 164 * 3000  # the paper: 1 update per env step
    assert count_updates(200, 50, 100, 2) == 4
    assert count_updates(10, 0, [5, "step"], 1) == 2
    with pytest.raises(ValueError, match="only steps"):
        count_updates(10, 0, [1, "episode"], 1)
    job = parse_protocol(TINY, "p.yml").jobs()[1]
    assert job_updates(job) == 4
    speed = measure_speed(job, seconds=0.05)
    assert speed.measured and speed.updates_per_second > 0 and speed.steps_per_second > 0


def test_committed_protocols_and_the_paper_dry_run(tmp_path, capsys):
    cpu = load_protocol(ROOT / "protocols" / "cpu_cartpole.yml")
    assert cpu.tasks == [ENV] and [m.label for m in cpu.methods][:6] == METHODS
    # One network size and update ratio shared by every method (the paper's protocol)
    assert {"policy_kwargs", "batch_size", "train_freq", "gradient_steps"} <= set(cpu.shared)
    # The table's seeds are not those the configuration was chosen on (the learning check's 0-2)
    seeds = cpu.methods[0].seeds
    assert len(seeds) == 5 and not set(seeds) & {0, 1, 2}
    variants = {m.label: (m.algo, m.hyperparams, len(m.seeds)) for m in cpu.methods[6:]}
    assert variants == {
        "mpac_nonrobust": ("mpac", {"robust": False}, 1),
        "mpac_fixed": ("mpac", {"weighting": "fixed"}, 1),
        "mpac_cost_expectation": ("mpac", {"cost_risk": "expectation"}, 1),
    }
    assert len(cpu.jobs()) == 6 * 5 + 3 and cpu.n_timesteps == 100_000
    assert all(job.n_episodes() == 21 * 3 for job in cpu.jobs())

    # How the configuration was chosen: MPO variants on other seeds, with the table's shared settings
    selection = load_protocol(ROOT / "protocols" / "cpu_cartpole_selection.yml")
    assert selection.shared == cpu.shared and selection.n_timesteps == cpu.n_timesteps
    assert {m.algo for m in selection.methods} == {"mpo"} and selection.evaluation == cpu.evaluation
    assert not {seed for m in selection.methods for seed in m.seeds} & set(seeds)

    # The same table with the selection's learning rate: only the name and the learning rate differ
    rerun = load_protocol(ROOT / "protocols" / "cpu_cartpole_lr1e3.yml")
    assert rerun.shared == {**cpu.shared, "learning_rate": 1e-3} and rerun.name == "cpu_cartpole_lr1e3"
    fields = [(m.label, m.algo, m.hyperparams, m.seeds) for m in cpu.methods]
    assert [(m.label, m.algo, m.hyperparams, m.seeds) for m in rerun.methods] == fields
    same = ("n_timesteps", "tasks", "training", "evaluation", "report")
    assert [getattr(rerun, key) for key in same] == [getattr(cpu, key) for key in same]

    paper = ROOT / "protocols" / "paper.yml"
    argv = [str(paper), "--dry-run", "--updates-per-second", "5", "-o", str(tmp_path / "r"), "--n-jobs", "10"]
    assert load_script("reproduce").main(argv) == 0
    out = capsys.readouterr().out
    for method in METHODS:
        for task in PAPER_TASKS:
            for seed in range(5):
                assert f"  [todo] {method}/{task}/seed {seed}\n" in out
    assert "Protocol paper" in out and "Jobs (165):" in out and out.count("  [todo] ") == 165
    # Table 2: 500k steps, 10k initial random steps, then 3000-step phases each followed by 3000 updates
    assert "| mpac | WalkerWalk-RWRL | 5 | 492000 | 713000 | 5.00 | - | 27.33 | 136.7 |" in out
    assert "Total: 4510.0 core-hours for 165 jobs" in out and "at least 451.0 h with 10 jobs" in out
    assert "env steps not counted" in out
    assert "-params 'policy_kwargs:dict(net_arch=[256, 256, 256])' batch_size:256" in out
    assert not (tmp_path / "r").exists()  # a dry run writes nothing


def test_dry_run_estimates_what_is_left_from_the_durations_finished_jobs_recorded(tmp_path, capsys):
    protocol = write_protocol(tmp_path / "tiny.yml", seeds=4)
    jobs = load_protocol(protocol).jobs()  # mpo and mpac_fixed, seeds 0-3, seed by seed
    out, logs = tmp_path / "res", tmp_path / "logs"
    (out / "episodes").mkdir(parents=True)
    # mpo seeds 0-2 finished in 1 h, 1.5 h and 4 h (train + evaluate); mpac_fixed has no finished job
    for i, train in ((0, 3000), (2, 4800), (4, 13800)):
        (out / "episodes" / f"{jobs[i].key}.csv").write_text("algo\n")
        settings = {"job": jobs[i].settings(), "seconds": {"train": train, "evaluate": 600}}
        (out / "episodes" / f"{jobs[i].key}.settings.json").write_text(json.dumps(settings))
    argv = [str(protocol), "-o", str(out), "-f", str(logs), "--dry-run", "--n-jobs", "2"]
    assert load_script("reproduce").main([*argv, "--updates-per-second", "0.001"]) == 0
    printed = capsys.readouterr().out
    assert "still to run: 5 jobs, 5.6 core-hours" in printed  # 4 updates / 0.001 per s = 1.11 h per job
    table = printed[printed.index("Still to run, at the durations the finished jobs recorded") :]
    assert "| mpo | CartpoleSwingup-RWRL | 1 | 3 | 1.50 | recorded | 1.5 |" in table  # the median
    assert "| mpac_fixed | CartpoleSwingup-RWRL | 4 | 0 | 1.11 | speed | 4.4 |" in table
    assert "Total: 5.9 core-hours, at least 3.0 h with 2 jobs at a time" in table
    # a settings file without durations (an older one) counts as no finished job
    (out / "episodes" / f"{jobs[2].key}.settings.json").write_text(json.dumps({"job": jobs[2].settings()}))
    assert load_script("reproduce").main([*argv, "--updates-per-second", "0.001"]) == 0
    assert "| mpo | CartpoleSwingup-RWRL | 1 | 2 | 2.50 | recorded | 2.5 |" in capsys.readouterr().out
    # a retry that kept an earlier run's model records the evaluation; the training's is in its marker
    settings = {"job": jobs[2].settings(), "seconds": {"evaluate": 600}}
    (out / "episodes" / f"{jobs[2].key}.settings.json").write_text(json.dumps(settings))
    (logs / jobs[2].key).mkdir(parents=True)
    (logs / jobs[2].key / "trained.json").write_text(json.dumps({"seconds": 4800}))
    assert load_script("reproduce").main([*argv, "--updates-per-second", "0.001"]) == 0
    assert "| mpo | CartpoleSwingup-RWRL | 1 | 3 | 1.50 | recorded | 1.5 |" in capsys.readouterr().out
    # nothing finished: no such table
    shutil.rmtree(out / "episodes")
    assert load_script("reproduce").main([*argv, "--updates-per-second", "0.001"]) == 0
    assert "at the durations the finished jobs recorded" not in capsys.readouterr().out


# --------------------------------------------------------------------------- running a protocol
def test_two_job_protocol_end_to_end_rerun_and_refusals(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    reproduce = load_script("reproduce")
    # the Zoo evaluates every 100 steps (1 episode), so the run ends with training curves too, and the
    # training prints SB3's tables (verbose 1), so with its diagnostics
    training = {**TINY["training"], "eval_freq": 100, "eval_episodes": 1, "verbose": 1}
    protocol = write_protocol(tmp_path / "tiny.yml", training=training)
    argv = [str(protocol), "-o", "res", "-f", "logs", "--n-jobs", "2"]
    # a selection first (--methods/--seeds): only its job runs, and the report waits for the rest
    assert reproduce.main([*argv, "--methods", "mpac_fixed", "--seeds", "0"]) == 0
    out = capsys.readouterr().out
    assert "Selected 1 of the 2 jobs (--methods/--seeds), 1 to run" in out
    assert "1 jobs finished now, 0 failed, 0 finished before" in out
    assert "1 jobs of the protocol were not selected and are still to run; no report yet." in out
    assert sorted(p.name for p in (tmp_path / "res" / "episodes").glob("*.csv")) == [f"{KEYS[1]}.csv"]
    assert not (tmp_path / "res" / "report").exists()
    # its training curve and diagnostics are gathered as it ends, before the report (the run folders and
    # job logs they come from are not committed)
    import pandas as pd

    early = pd.read_csv(tmp_path / "res" / "training_curves.csv")
    assert set(zip(early.label, early.seed, strict=True)) == {("mpac_fixed", 0)}
    early = pd.read_csv(tmp_path / "res" / "training_diagnostics.csv")
    assert set(early.label) == {"mpac_fixed"}
    assert reproduce.main(argv) == 0  # the rest, then the report
    out = capsys.readouterr().out
    assert "2 jobs, 1 finished, 1 to run" in out and "1 jobs finished now, 0 failed, 1 finished before" in out
    assert "| MPO | 100.0 [" in out and "| MPAC (fixed weights) |" in out
    check_job_rows(tmp_path / "res")
    settings = json.loads((tmp_path / "res" / "episodes" / f"{KEYS[1]}.settings.json").read_text())
    assert settings["max_episode_steps"] == 10 and settings["episodes"] == 3
    assert settings["job"]["hyperparams"]["weighting"] == "fixed" and settings["job"]["n_timesteps"] == 200
    assert settings["commands"]["train"].startswith("python scripts/train.py --algo mpac")
    assert settings["versions"]["torch"] and settings["versions"]["numpy"]
    # what training ran on, recorded as it started: the CPU and torch's kernels for it too
    train_versions = settings["train_versions"]
    assert train_versions["torch_cpu_capability"] and train_versions["git_dirty"] in (True, False, None)
    assert set(train_versions) == set(settings["versions"])
    assert (
        settings["zoo_hyperparams"]["weighting"] == "fixed" and settings["zoo_hyperparams"]["gamma"] == 0.99
    )
    # small files only in the results folder: no models, no buffers, no staging left
    names = sorted(str(p.relative_to(tmp_path / "res")) for p in (tmp_path / "res").rglob("*") if p.is_file())
    assert not any(n.endswith((".zip", ".pkl")) or ".staging" in n for n in names)
    assert "protocol.yml" in names and "report/table1.md" in names and "report/fig4_robustness.png" in names
    assert (tmp_path / "logs" / KEYS[0] / "mpo" / f"{ENV}_1" / f"{ENV}.zip").is_file()
    curves = __import__("pandas").read_csv(tmp_path / "res" / "training_curves.csv")
    assert list(zip(curves.label, curves.timesteps, strict=True)) == [("mpo", 100), ("mpo", 200)] + [
        ("mpac_fixed", 100),
        ("mpac_fixed", 200),
    ]
    assert "training_curves.png" in names
    # ... and the diagnostics their training printed: MPAC's safety switch, both jobs' policy std
    diagnostics = __import__("pandas").read_csv(tmp_path / "res" / "training_diagnostics.csv")
    keys = diagnostics.groupby("label")["key"].agg(set)
    assert "train/cost_mode_fraction" in keys["mpac_fixed"] and "train/cost_mode_fraction" not in keys["mpo"]
    assert {"train/policy_std", "train/phi_reward"} <= keys["mpo"] and "train/phi_task" in keys["mpac_fixed"]
    assert "training_diagnostics.png" in names
    for job in load_protocol(protocol).jobs():  # what the diagnostics read: each attempt's start, the end
        text = job.log_path(tmp_path / "logs").read_text()
        assert text.startswith(JOB_LOG_START) and job.log_says_finished(text)

    # the report is what scripts/report.py writes from the committed episode CSVs, byte for byte
    command = reproduce.report_command(load_protocol(protocol), Path("res"))
    assert command[:5] == ["python", "scripts/report.py", "res/episodes", "-o", "res/report"]
    assert load_script("report").main([*command[2:4], "again", *command[5:]]) == 0
    for name in REPORT_TEXT_FILES:
        assert (tmp_path / "again" / name).read_bytes() == (tmp_path / "res" / "report" / name).read_bytes()
    capsys.readouterr()

    before = {key: (tmp_path / "res" / "episodes" / f"{key}.csv").stat().st_mtime_ns for key in KEYS}
    assert reproduce.main(argv) == 0  # nothing to do: no job runs, the report is written again
    out = capsys.readouterr().out
    assert "2 jobs, 2 finished, 0 to run" in out and out.count("[skip]") == 2
    assert before == {key: (tmp_path / "res" / "episodes" / f"{key}.csv").stat().st_mtime_ns for key in KEYS}
    assert reproduce.main([*argv, "--dry-run", "--updates-per-second", "10"]) == 0
    assert "[done] mpo/CartpoleSwingup-RWRL/seed 0" in capsys.readouterr().out

    # an edited protocol is refused where it disagrees with finished results, naming the difference
    edited = write_protocol(tmp_path / "tiny.yml", n_timesteps=300, training=training)
    assert reproduce.main([str(edited), *argv[1:]]) == 2
    err = capsys.readouterr().err
    assert f"res/episodes/{KEYS[0]}.csv was made with other settings (n_timesteps: 200 then, 300 now)" in err
    assert "write to another results folder (-o)" in err
    write_protocol(tmp_path / "tiny.yml", training=training)
    (tmp_path / "res" / "episodes" / "crpo_x_seed0.csv").write_text("algo\n")
    assert reproduce.main(argv) == 2
    assert "holds results of jobs this protocol does not have: crpo_x_seed0.csv" in capsys.readouterr().err
    (tmp_path / "res" / "episodes" / "crpo_x_seed0.csv").unlink()
    # so is an edit of the Zoo file since the jobs ran (here: MPO's target EMA)
    zoo_entries = protocol_module._zoo_entries
    edited_zoo = {env: {**entry, "tau": 0.01} for env, entry in zoo_entries("mpo").items()}
    monkeypatch.setattr(
        protocol_module, "_zoo_entries", lambda algo: edited_zoo if algo == "mpo" else zoo_entries(algo)
    )
    assert reproduce.main(argv) == 2
    err = capsys.readouterr().err
    assert f"res/episodes/{KEYS[0]}.csv was made with other Zoo hyperparameters" in err
    assert f"zoo_hyperparams/mpo.yml's {ENV} entry: tau: 0.005 then, 0.01 now" in err
    assert f"{KEYS[1]}.csv" not in err  # the MPAC job's Zoo entry is unchanged


def reproduce_command(protocol: Path, *options: str) -> list[str]:
    """``python scripts/reproduce.py <protocol> -o res -f logs <options>`` (run in tmp_path)."""
    script = str(ROOT / "scripts" / "reproduce.py")
    return [sys.executable, script, str(protocol), "-o", "res", "-f", "logs", *options]


def test_killed_mid_job_resumes_without_lost_or_duplicated_rows(tmp_path):
    protocol = write_protocol(tmp_path / "tiny.yml")
    command = reproduce_command(protocol, "--n-jobs", "1", "--no-report")
    first_csv = tmp_path / "res" / "episodes" / f"{KEYS[0]}.csv"
    second_train_dir = tmp_path / "logs" / KEYS[1]
    process = subprocess.Popen(
        command, cwd=tmp_path, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.time() + HANG_S
        while not (first_csv.is_file() and second_train_dir.is_dir()) and time.time() < deadline:
            assert process.poll() is None, "reproduce.py ended before it could be killed in its second job"
            time.sleep(0.02)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the driver and its job's process
        process.wait()
    assert first_csv.is_file() and not (tmp_path / "res" / "episodes" / f"{KEYS[1]}.csv").exists()
    first = first_csv.read_bytes(), first_csv.stat().st_ino
    # what a kill in the middle of the evaluation would leave: some rows staged (and counted nowhere)
    staged = tmp_path / "res" / ".staging" / KEYS[1] / f"mpac_fixed_{ENV}.csv"
    staged.parent.mkdir(parents=True, exist_ok=True)
    staged.write_text(
        "algo,env,seed,parameter,value,episode\nmpac_fixed,CartpoleSwingup-RWRL,0,pole_length,1.0,0\n"
    )

    result = subprocess.run(command[:-1], cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 jobs, 1 finished, 1 to run" in result.stdout
    assert f"[skip] mpo/{ENV}/seed 0: finished already" in result.stdout
    assert (first_csv.read_bytes(), first_csv.stat().st_ino) == first  # never redone
    check_job_rows(tmp_path / "res")
    log = (tmp_path / "logs" / "job_logs" / f"{KEYS[1]}.log").read_text()
    assert (
        log.count("#### reproduce.py job start") == 2 and "removing the leftovers of an unfinished run" in log
    )
    assert (tmp_path / "logs" / "job_logs" / f"{KEYS[0]}.log").read_text().count(
        "#### reproduce.py job start"
    ) == 1
    assert not (tmp_path / "res" / ".staging" / KEYS[1]).exists()
    assert "| MPAC (fixed weights) |" in result.stdout


def test_a_local_ray_instance_runs_its_workers_at_normal_priority():
    """Ray's default worker niceness (15) starves the jobs beside other work; init_ray's instance uses 0."""
    ray = pytest.importorskip("ray")
    from sb3_mpac.jobs import init_ray

    names = ("RAY_ADDRESS", "RAY_worker_niceness", "RAY_USAGE_STATS_ENABLED")
    saved = {k: os.environ.pop(k) for k in names if k in os.environ}
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    try:
        init_ray("local", num_cpus=1)
        niceness = ray.get(ray.remote(num_cpus=1)(lambda: os.nice(0)).remote(), timeout=HANG_S)
    finally:
        ray.shutdown()
        for k in names:
            os.environ.pop(k, None)
        os.environ.update(saved)
    assert niceness == os.nice(0)  # the driver's own (0 unless the tests run niced)


def test_ray_backend_runs_the_jobs_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("ray")
    protocol = write_protocol(tmp_path / "tiny.yml")
    # a new local instance with 1 CPU: one job at a time
    command = reproduce_command(protocol, "--backend", "ray", "--n-jobs", "1")
    # no RAY_worker_niceness here: sb3_mpac.jobs.init_ray sets it for the instance it starts (Ray's own 15
    # starved these jobs: over 900 s beside two training runs; 62 s beside them with niceness 0)
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "RAY_worker_niceness")}
    env |= {"RAY_USAGE_STATS_ENABLED": "0"}
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 jobs finished now, 0 failed" in result.stdout and "| MPAC (fixed weights) |" in result.stdout
    check_job_rows(tmp_path / "res")


# --------------------------------------------------------------------------- committed results
# the CPU Table 1 (the README's headline table, with the recommended MPAC and MPAC as the paper specifies
# it), the first CPU table (the paper's MPAC only) and that table at the paper's learning rate 3e-4, in
# docs/results.md in this order
TABLES = (
    ROOT / "results" / "cpu_cartpole_v4",
    ROOT / "results" / "cpu_cartpole_lr1e3",
    ROOT / "results" / "cpu_cartpole",
)


def committed_results() -> list[Path]:
    """Every committed run of a protocol: a results folder with the protocol copy reproduce.py writes.

    Taken from git where there is a checkout, so that a developer's uncommitted, ignored runs are left out.
    """
    listed = subprocess.run(
        ["git", "ls-files", "--", "results/*/protocol.yml"], cwd=ROOT, capture_output=True, text=True
    )
    if listed.returncode == 0 and listed.stdout.strip():
        return sorted((ROOT / line).parent for line in listed.stdout.split())
    return sorted(path.parent for path in (ROOT / "results").glob("*/protocol.yml"))


RESULTS = committed_results()


def test_the_table_runs_are_among_the_committed_results():
    assert set(TABLES) <= set(RESULTS)


@pytest.mark.parametrize("results", TABLES, ids=lambda path: path.name)
def test_the_results_page_tables_have_every_job_of_their_protocol(results):
    protocol_jobs = load_protocol(results / "protocol.yml").jobs()
    jobs = {job.key for job in protocol_jobs}
    # with evaluation.best_feasible, each job's best model within the budget too, as "<label>_selected"
    jobs |= {job.selected_key for job in protocol_jobs if job.evaluation.get("best_feasible")}
    assert {p.stem for p in (results / "episodes").glob("*.csv")} == jobs
    assert all((results / "episodes" / f"{key}.settings.json").is_file() for key in jobs)


@pytest.mark.parametrize("results", RESULTS, ids=lambda path: path.name)
def test_committed_report_is_what_the_report_code_computes_from_the_committed_csvs(results, tmp_path):
    from sb3_mpac.evaluation.report import make_report

    if not (results / "report" / "table1.md").is_file():
        pytest.skip(f"{results} has no report yet")
    protocol = load_protocol(results / "protocol.yml")
    make_report(
        results / "episodes",
        tmp_path,
        reference=protocol.report["reference"],
        cost_limit=protocol.evaluation["cost_limit"],
        reps=protocol.report["reps"],
        seed=protocol.report["seed"],
    )
    for name in REPORT_TEXT_FILES:
        assert (tmp_path / name).read_bytes() == (results / "report" / name).read_bytes(), name
    assert sorted(p.name for p in tmp_path.glob("*.png")) == sorted(
        p.name for p in (results / "report").glob("*.png")
    )


def job_keys(rows) -> set[str]:
    """The job keys (``<label>_<env>_seed<S>``) of a results table's rows."""
    keys = rows[["label", "env", "seed"]].drop_duplicates().itertuples(index=False)
    return {f"{label}_{env}_seed{seed}" for label, env, seed in keys}


@pytest.mark.parametrize("results", RESULTS, ids=lambda path: path.name)
def test_committed_training_curves_cover_exactly_the_committed_jobs(results):
    import pandas as pd

    if not (results / "training_curves.csv").is_file():
        pytest.skip(f"{results} has no training_curves.csv")
    from sb3_mpac.evaluation.callbacks import SELECTED_SUFFIX

    curves = pd.read_csv(results / "training_curves.csv")
    protocol = load_protocol(results / "protocol.yml")
    # finished jobs whose run folders were lost before their curves were gathered are listed instead
    lost = results / "training_curves_missing.csv"
    missing = pd.read_csv(lost) if lost.is_file() else curves.iloc[:0]
    assert not job_keys(curves) & job_keys(missing)
    trained = pd.concat([curves[["label", "env", "seed"]], missing[["label", "env", "seed"]]])
    expected = job_keys(trained)
    if protocol.evaluation.get("best_feasible"):  # each trained job's selected model has its own rows
        keys = trained.drop_duplicates().itertuples(index=False)
        expected |= {f"{label}{SELECTED_SUFFIX}_{env}_seed{seed}" for label, env, seed in keys}
    assert expected == {p.stem for p in (results / "episodes").glob("*.csv")}
    steps = protocol.training["eval_freq"] * np.arange(
        1, protocol.n_timesteps // protocol.training["eval_freq"] + 1
    )
    for _, run in curves.groupby(["label", "env", "seed"]):
        assert list(run.timesteps) == list(steps)


@pytest.mark.parametrize("results", RESULTS, ids=lambda path: path.name)
def test_committed_training_diagnostics_are_of_committed_jobs_and_consistent(results):
    import pandas as pd

    if not (results / "training_diagnostics.csv").is_file():
        pytest.skip(f"{results} has no training_diagnostics.csv")
    diagnostics = pd.read_csv(results / "training_diagnostics.csv")
    # a subset: the logs of jobs that ran on another machine may be there only
    jobs = job_keys(diagnostics)
    assert jobs and jobs <= {p.stem for p in (results / "episodes").glob("*.csv")}
    n_timesteps = load_protocol(results / "protocol.yml").n_timesteps
    assert diagnostics.timesteps.between(1, n_timesteps).all()
    assert not diagnostics.duplicated(["label", "env", "seed", "timesteps", "key"]).any()
    cost_mode = diagnostics[diagnostics.key == "train/cost_mode_fraction"]
    assert cost_mode.value.between(0, 1).all()
    # the influence weights of each update block sum to 1 (up to the 3 printed digits of each)
    phi = diagnostics[diagnostics.key.str.startswith("train/phi_")]
    sums = phi.groupby(["label", "env", "seed", "timesteps"]).value.sum()
    assert ((sums - 1).abs() < 0.01).all(), sums[(sums - 1).abs() >= 0.01]
    if (results / "training_curves.png").is_file() and not cost_mode.empty:
        assert (results / "training_diagnostics.png").is_file()


def test_results_page_cost_mode_and_weight_numbers_are_those_of_the_committed_diagnostics():
    import pandas as pd

    page = " ".join((ROOT / "docs" / "results.md").read_text().split())
    diagnostics = pd.read_csv(ROOT / "results" / "cpu_cartpole_lr1e3" / "training_diagnostics.csv")
    cost_mode = diagnostics[diagnostics.key == "train/cost_mode_fraction"]
    family = cost_mode[cost_mode.label.str.startswith("mpac")]
    # MPAC's seed 14 is described on its own; the other MPAC runs together
    seed14 = (family.label == "mpac") & (family.seed == 14)
    mpac = family[~seed14]
    late, last = mpac[mpac.timesteps >= 72_000].value.max(), mpac[mpac.timesteps > 90_000].value.max()
    assert (
        f"at most {100 * late:.1f}% of a logged block's updates (at most {100 * last:.1f}% in the last"
        in page
    )
    assert (
        f"at least {100 * family[family.timesteps.between(20_000, 32_000)].value.min():.1f}% from 20k to 32k"
        in page
    )
    end14 = family[seed14 & (family.timesteps > 90_000)].value
    shares = f"{100 * end14.min():.0f}-{100 * end14.max():.0f}%"
    assert f"was still in it in {shares} of the updates of its last" in page
    ends = cost_mode[cost_mode.timesteps > 90_000].groupby("label").value
    lo, hi = ends.min() * 100, ends.max() * 100
    assert f"CRPO ({lo['crpo']:.0f}-{hi['crpo']:.0f}% in its last 10k steps) and RAMU (" in page
    assert f"and RAMU ({lo['ramu']:.0f}-{hi['ramu']:.0f}%) kept switching" in page
    phi = diagnostics[diagnostics.label.str.startswith("mpac") & diagnostics.key.str.startswith("train/phi_")]
    assert f"(`train/phi_*` between {phi.value.min():.2f} and {phi.value.max():.2f} all through" in page


def test_results_page_shows_the_committed_tables_beside_the_papers():
    page = (ROOT / "docs" / "results.md").read_text()
    tables = [(results / "report" / "paper_comparison.md").read_text() for results in TABLES]
    assert all(table in page for table in tables)
    # the main table comes first, then the tables before it
    positions = [page.index(table) for table in tables]
    assert positions == sorted(positions)
    # ... and the selection's nominal returns per seed, from its committed report
    selection = (ROOT / "results" / "cpu_cartpole_selection" / "report" / "paper_comparison.md").read_text()
    assert selection[selection.index("| At the nominal") :].rstrip("\n") in page


def test_readme_shows_the_headline_table():
    """The README's results summary shows Table 1 of the main CPU table as the report wrote it: every row of
    a final policy, in the report's order (the rows of the selected models are on the results page)."""
    readme = (ROOT / "README.md").read_text()
    comparison = (TABLES[0] / "report" / "paper_comparison.md").read_text()
    table1 = comparison[: comparison.index("\n\n")].split("\n")
    assert table1[0].startswith("| Algorithm |")
    final = [row for row in table1 if "(selected) |" not in row]
    assert any(row.startswith("| MPAC |") for row in final)
    assert any(row.startswith("| MPAC (paper) |") for row in final)
    assert "\n".join(final) + "\n" in readme


def test_a_job_killed_after_a_snapshot_resumes_from_it_to_the_uninterrupted_rows(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    reproduce = load_script("reproduce")
    tiny = {**TINY, "n_timesteps": 400, "variants": {}, "training": {**TINY["training"], "verbose": 1}}
    protocol = tmp_path / "tiny.yml"
    protocol.write_text(yaml.safe_dump(tiny, sort_keys=False))
    snapshots = ["--snapshot-freq", "100", "--n-jobs", "1"]
    assert reproduce.main([str(protocol), "-o", "straight", "-f", "logs_straight", *snapshots]) == 0
    (job,) = load_protocol(protocol).jobs()
    log = job.log_path(tmp_path / "logs")
    command = [
        sys.executable,
        str(ROOT / "scripts" / "reproduce.py"),
        str(protocol),
        "-o",
        "res",
        "-f",
        "logs",
    ]
    process = subprocess.Popen([*command, *snapshots], start_new_session=True, stdout=subprocess.DEVNULL)
    start = time.monotonic()
    while "[snapshot] step 100" not in (log.read_text() if log.exists() else ""):
        assert process.poll() is None and time.monotonic() - start < HANG_S, (
            "no snapshot before the run ended"
        )
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the driver and its job's process
    process.wait()
    assert not (tmp_path / "res" / "episodes" / f"{job.key}.csv").exists()
    capsys.readouterr()
    assert reproduce.main([str(protocol), "-o", "res", "-f", "logs", *snapshots, "--no-report"]) == 0
    assert "resuming the interrupted training from its snapshot at step" in log.read_text()
    straight, resumed = (read_rows(tmp_path / d / "episodes" / f"{job.key}.csv") for d in ("straight", "res"))
    assert [(r["return"], r["cost"]) for r in resumed] == [(r["return"], r["cost"]) for r in straight]
    assert len(straight) >= 2
    trained = json.loads((tmp_path / "logs" / job.key / "trained.json").read_text())
    assert trained["resumed_at"][0] >= 100 and not list((tmp_path / "logs").rglob("snapshot.pkl"))
    assert trained["resumed_versions"][0]["cpu"] == trained["versions"]["cpu"]  # each attempt's machine


def test_a_snapshot_resumes_only_with_the_settings_zoo_entry_and_versions_it_started_with(tmp_path):
    import pickle

    from sb3_mpac.common.snapshot import LOADED_SOURCE, SNAPSHOT_FORMAT

    reproduce = load_script("reproduce")
    (job, _) = load_protocol(write_protocol(tmp_path / "tiny.yml")).jobs()
    files = reproduce.JobFiles.of(job, tmp_path / "res", tmp_path / "logs")
    snapshot = files.train_dir / job.algo / f"{job.env_id}_1" / "snapshot.pkl"
    snapshot.parent.mkdir(parents=True)
    header = {
        "format": SNAPSHOT_FORMAT,
        "num_timesteps": 100,
        "total_timesteps": 200,
        "source": LOADED_SOURCE,
    }
    snapshot.write_bytes(pickle.dumps(header))
    started = {
        "train": job.train_settings(),
        "zoo_hyperparams": job.zoo_hyperparams(),
        "versions": reproduce._versions(),
    }

    def decision(**changes) -> tuple:
        (files.train_dir / reproduce.STARTED_MARKER).write_text(json.dumps({**started, **changes}))
        return reproduce._snapshot_to_resume(job, files)

    assert decision() == (snapshot, None)
    assert (
        decision(train={**started["train"], "seed": 99})[1]
        == "its snapshot was written with other training settings"
    )
    assert "zoo_hyperparams/mpo.yml was edited" in decision(zoo_hyperparams={"gamma": 0.5})[1]
    older = {**started["versions"], "torch": "0.0.1", "git_commit": "another", "cpu": "another CPU"}
    assert (
        decision(versions=older)[1] == "its training started with other torch"
    )  # the commit, CPU may differ
    assert decision(versions={**started["versions"], "git_commit": "another", "git_dirty": True}) == (
        snapshot,
        None,
    )
    snapshot.write_bytes(pickle.dumps({**header, "source": "0" * 64}))
    assert decision()[1] == "its snapshot was written by other package sources"
    snapshot.write_bytes(b"not a pickle")
    assert "cannot be read" in decision()[1]
    # a saved model's step count, which says whether a training that exited 0 finished
    import zipfile

    with zipfile.ZipFile(tmp_path / "m.zip", "w") as z:
        z.writestr("data", json.dumps({"num_timesteps": 150}))
    assert reproduce._saved_steps(str(tmp_path / "m.zip")) == 150
    assert reproduce._saved_steps(str(tmp_path / "none.zip")) is None


def test_jobs_with_a_resumable_snapshot_run_before_new_ones(tmp_path):
    import pickle

    from sb3_mpac.common.snapshot import LOADED_SOURCE, SNAPSHOT_FORMAT

    reproduce = load_script("reproduce")
    jobs = load_protocol(write_protocol(tmp_path / "tiny.yml")).jobs()
    files = {job.key: reproduce.JobFiles.of(job, tmp_path / "res", tmp_path / "logs") for job in jobs}
    assert reproduce.resume_first(jobs, files) == (jobs, [])  # nothing interrupted: the protocol's order
    first, second = jobs
    train_dir = files[second.key].train_dir
    snapshot = train_dir / second.algo / f"{second.env_id}_1" / "snapshot.pkl"
    snapshot.parent.mkdir(parents=True)
    header = {
        "format": SNAPSHOT_FORMAT,
        "num_timesteps": 100,
        "total_timesteps": 200,
        "source": LOADED_SOURCE,
    }
    snapshot.write_bytes(pickle.dumps(header))
    started = {"train": second.train_settings(), "zoo_hyperparams": second.zoo_hyperparams()}
    (train_dir / reproduce.STARTED_MARKER).write_text(
        json.dumps({**started, "versions": reproduce._versions()})
    )
    assert reproduce.resume_first(jobs, files) == ([second, first], [second])
    # a snapshot that would not resume (other package sources) does not move its job
    snapshot.write_bytes(pickle.dumps({**header, "source": "0" * 64}))
    assert reproduce.resume_first(jobs, files) == (jobs, [])


def test_best_feasible_adds_the_selected_model_rows_beside_the_final_ones(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    reproduce = load_script("reproduce")
    training = {**TINY["training"], "eval_freq": 100, "eval_episodes": 1}
    evaluation = {**TINY["evaluation"], "best_feasible": True}
    protocol = write_protocol(tmp_path / "tiny.yml", variants={}, training=training, evaluation=evaluation)
    argv = [str(protocol), "-o", "res", "-f", "logs", "--n-jobs", "1"]
    assert reproduce.main(argv) == 0
    out = capsys.readouterr().out
    episodes = tmp_path / "res" / "episodes"
    key, selected = KEYS[0], f"mpo_selected_{ENV}_seed0"
    assert sorted(p.name for p in episodes.iterdir()) == sorted(
        f"{k}{ext}" for k in (key, selected) for ext in (".csv", ".settings.json")
    )
    rows = read_rows(episodes / f"{selected}.csv")
    assert sorted(float(r["value"]) for r in rows) == [0.75, 1.0, 1.25] and {r["algo"] for r in rows} == {
        "mpo_selected"
    }
    settings = json.loads((episodes / f"{selected}.settings.json").read_text())
    assert settings["commands"]["evaluate"].endswith("--load-best-feasible --n-jobs 1 --no-progress")
    assert "--label mpo_selected" in settings["commands"]["evaluate"]
    assert "--eval-cost-limit 100.0" in settings["commands"]["train"]
    chosen = settings["selected"]
    assert (
        chosen["timestep"] in (100, 200)
        and chosen == json.loads((episodes / f"{key}.settings.json").read_text())["selected"]
    )
    run = tmp_path / "logs" / key / "mpo" / f"{ENV}_1"
    assert (run / "best_feasible_model.zip").is_file()
    assert "mpo_selected" in (tmp_path / "res" / "report" / "table1.csv").read_text()
    # the selected rows are part of the job: without them it is evaluated again, the model kept
    (episodes / f"{selected}.csv").unlink()
    assert reproduce.main(argv) == 0
    out = capsys.readouterr().out
    assert "1 jobs, 0 finished, 1 to run" in out
    log = load_protocol(protocol).jobs()[0].log_path(tmp_path / "logs").read_text()
    assert "keeping the model of an earlier run" in log
    assert (episodes / f"{selected}.csv").is_file()
    # results made before the option was set are not refused for it being off
    evaluation_off = {**TINY["evaluation"]}
    write_protocol(tmp_path / "off.yml", variants={}, training=training, evaluation=evaluation_off)
    job = load_protocol(tmp_path / "off.yml").jobs()[0]
    assert "best_feasible" not in job.settings()["evaluation"]


def test_best_feasible_needs_training_evaluations_and_a_free_label(tmp_path):
    message = problems({**TINY, "evaluation": {"best_feasible": True}}, tmp_path)
    assert "evaluation.best_feasible: needs the evaluations during training" in message
    variants = {"mpo_selected": {"algo": "mpo"}}
    training = {**TINY["training"], "eval_freq": 100}
    message = problems(
        {**TINY, "variants": variants, "training": training, "evaluation": {"best_feasible": True}}, tmp_path
    )
    assert "labelled <label>_selected, which mpo_selected already is" in message
    message = problems({**TINY, "training": training, "evaluation": {"best_feasible": "yes"}}, tmp_path)
    assert "evaluation.best_feasible: must be true or false, got 'yes'" in message


def test_every_committed_protocol_loads():
    paths = sorted((ROOT / "protocols").glob("*.yml"))
    assert len(paths) > 5
    for path in paths:
        protocol = load_protocol(path)  # raises ProtocolError naming the problems
        assert protocol.jobs(), path
    v3 = load_protocol(ROOT / "protocols" / "cpu_cartpole_v3.yml")
    assert v3.evaluation["best_feasible"] and {j.seed for j in v3.jobs()} == {65, 66, 67, 68, 69}
