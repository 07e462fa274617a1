"""Training diagnostics: SB3's printed logger tables parsed back, gathered by training_curves.py."""

from __future__ import annotations

import io
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml
from script_loader import load_script
from stable_baselines3.common.logger import HumanOutputFormat, Logger

from sb3_mpac.evaluation.train_log import NoTrainingTables, job_diagnostics, parse_sb3_tables
from sb3_mpac.protocol import JOB_LOG_START, load_protocol

ENV = "CartpoleSwingup-RWRL"
SPEC = {"name": "tiny", "tasks": [ENV], "methods": ["mpo", "crpo"], "seeds": 1, "n_timesteps": 200}
curves_script = load_script("training_curves")


def sb3_table(steps: int, cost_mode: float, phi: float = 0.5, train: bool = True) -> str:
    """What SB3's stdout logger prints for one dump (its own code, not a copy of its format)."""
    stream = io.StringIO()
    logger = Logger(folder=None, output_formats=[HumanOutputFormat(stream)])
    logger.record("rollout/ep_rew_mean", 123.456)
    logger.record("time/total_timesteps", steps)
    logger.record("time/fps", 1827)
    logger.record("untagged", 7.0)  # a key without a section, printed after the tagged ones
    if train:
        logger.record("train/cost_mode_fraction", cost_mode)
        logger.record("train/phi_task", phi)
        logger.record("train/phi_" + "x" * 40, 0.5)  # longer than SB3 prints: truncated, so skipped
        logger.record("train/actor_loss", 0.915)
        logger.record("train/learning_rate", "constant")  # not a number: skipped
        logger.record("train/n_updates", 29000, exclude="tensorboard")
    logger.dump(steps)
    return stream.getvalue()


def attempt(job, *tables: str, finished: bool = True) -> str:
    """One attempt at ``job`` in its reproduce.py job log: the start line, the output, the last line."""
    end = job.finished_line(63, f"res/episodes/{job.key}.csv") + "\n" if finished else ""
    start = f"{JOB_LOG_START} 2026-12-18T00:00:00: {job.name}\n$ python scripts/train.py ...\n"
    return start + "".join(tables) + end


@pytest.fixture
def job(tmp_path):
    (tmp_path / "tiny.yml").write_text(yaml.safe_dump(SPEC, sort_keys=False))
    return load_protocol(tmp_path / "tiny.yml").jobs()[1]  # crpo, seed 0


def test_sb3s_printed_tables_parse_back_to_their_keys_and_rounded_values():
    noise = "update 445/500 of this block (11.1/s), 47445 updates in all\nUsing cpu device\n"
    text = noise + sb3_table(4000, 0.0) + noise + sb3_table(8000, 0.076, phi=0.3125) + "Saving to x\n"
    tables = parse_sb3_tables(text)
    assert len(tables) == 2
    first, second = tables
    assert first["time/total_timesteps"] == 4000 and first["train/cost_mode_fraction"] == 0.0
    assert second["time/total_timesteps"] == 8000 and second["train/cost_mode_fraction"] == 0.076
    assert second["rollout/ep_rew_mean"] == 123.0  # 3 significant digits, as printed
    assert second["train/phi_task"] == 0.312 and second["train/n_updates"] == 29000
    assert "train/learning_rate" not in second  # "constant" is no number
    assert second["untagged"] == 7.0 and "train/untagged" not in second  # not indented: no section
    assert not any(key.endswith("...") or "xxx" in key for key in second)
    assert parse_sb3_tables(noise) == []


def test_a_jobs_diagnostics_are_its_last_training_attempts_kept_keys(tmp_path, job):
    log = tmp_path / f"{job.key}.log"
    killed = attempt(job, sb3_table(4000, 0.9), "KeyboardInterrupt\n", finished=False)
    last = attempt(
        job, sb3_table(4000, 0.25), sb3_table(6000, 0.0, train=False), sb3_table(8000, 0.5, phi=1.0)
    )
    log.write_text(killed + last)
    rows = job_diagnostics(job, log)
    assert list(rows.columns) == ["label", "env", "seed", "timesteps", "key", "value"]
    assert set(rows.label) == {"crpo"} and set(rows.env) == {ENV} and set(rows.seed) == {0}
    cost_mode = rows[rows.key == "train/cost_mode_fraction"]
    assert list(zip(cost_mode.timesteps, cost_mode.value, strict=True)) == [(4000, 0.25), (8000, 0.5)]
    # the kept keys only (no loss, no fps); rollout/ keys of every dump, with or without train/ keys
    assert set(rows.key) == {"rollout/ep_rew_mean", "train/cost_mode_fraction", "train/phi_task"}
    assert list(rows[rows.key == "rollout/ep_rew_mean"].timesteps) == [4000, 6000, 8000]
    # a retry that kept the trained model only evaluates: the attempt that trained is read
    retry = attempt(job, "[reproduce] keeping the model of an earlier run\nEvaluating 1 trained runs\n")
    log.write_text(
        attempt(job, sb3_table(4000, 0.75), "Traceback (evaluation killed)\n", finished=False) + retry
    )
    assert job_diagnostics(job, log).query("key == 'train/cost_mode_fraction'").value.tolist() == [0.75]
    # a NaN value is dropped, not written
    log.write_text(attempt(job, sb3_table(4000, float("nan"))))
    assert "train/cost_mode_fraction" not in set(job_diagnostics(job, log).key)
    # not a finished job's log (an unfinished run here): refused, so that rows made elsewhere are kept
    log.write_text(attempt(job, sb3_table(4000, 0.25), finished=False))
    with pytest.raises(NoTrainingTables, match="is not a finished job's log"):
        job_diagnostics(job, log)
    log.write_text(attempt(job, "Using cpu device\n"))  # trained with verbose 0
    with pytest.raises(NoTrainingTables, match="no attempt in .* printed a training table"):
        job_diagnostics(job, log)
    with pytest.raises(FileNotFoundError):
        job_diagnostics(job, tmp_path / "nowhere.log")


def test_training_curves_writes_the_diagnostics_keeps_those_of_jobs_logged_elsewhere(tmp_path, capsys):
    protocol = tmp_path / "tiny.yml"
    protocol.write_text(yaml.safe_dump(SPEC, sort_keys=False))
    out, logs = tmp_path / "res", tmp_path / "logs"
    (out / "episodes").mkdir(parents=True)
    jobs = load_protocol(protocol).jobs()
    for i, job in enumerate(jobs):
        run = logs / job.key / job.algo / f"{ENV}_1"
        run.mkdir(parents=True)
        costs = np.zeros((1, 1))
        np.savez(run / "evaluations.npz", timesteps=np.array([100]), results=np.ones((1, 1)), costs=costs)
        (out / "episodes" / f"{job.key}.csv").write_text("algo\n")
        job.log_path(logs).parent.mkdir(parents=True, exist_ok=True)
        job.log_path(logs).write_text(attempt(job, sb3_table(100, 0.5 * i)))
    argv = [str(protocol), "-o", str(out), "-f", str(logs)]
    assert curves_script.main(argv) == 0
    printed = capsys.readouterr().out
    csv, png = out / "training_diagnostics.csv", out / "training_diagnostics.png"
    assert f"2 of 2 finished jobs -> {csv}, {png}" in printed
    before = pd.read_csv(csv)
    cost_mode = before[before.key == "train/cost_mode_fraction"]
    assert list(zip(cost_mode.label, cost_mode.value, strict=True)) == [("crpo", 0.5), ("mpo", 0.0)]
    assert png.read_bytes()[:4] == b"\x89PNG"
    # continued on another machine: the first job's log is not here, its committed rows stay
    log = jobs[0].log_path(logs)
    log.unlink()
    assert curves_script.main(argv) == 0
    pd.testing.assert_frame_equal(pd.read_csv(csv), before)
    # so do they when the log here is of an unfinished attempt, or of a training with verbose 0
    for text in (attempt(jobs[0], sb3_table(100, 0.9), finished=False), attempt(jobs[0], "Using cpu\n")):
        log.write_text(text)
        assert curves_script.main(argv) == 0
        pd.testing.assert_frame_equal(pd.read_csv(csv), before)
    log.unlink()
    # ... and with neither log nor rows, the job is named and the others are written
    csv.write_text(before[before.label != jobs[0].label].to_csv(index=False))
    capsys.readouterr()
    assert curves_script.main(argv) == 0
    printed = capsys.readouterr().out
    assert "1 of 2 finished jobs -> " in printed
    assert f"note: {jobs[0].name}: finished, but no finished job log with training tables under" in printed
    # a diagnostics CSV of other columns is refused, not overwritten; the curves are written first
    csv.write_text("a,b\n1,2\n")
    (out / "training_curves.csv").unlink()
    assert curves_script.main(argv) == 2
    assert "has columns ['a', 'b'], expected ['label', 'env', 'seed'" in capsys.readouterr().err
    assert csv.read_text() == "a,b\n1,2\n" and (out / "training_curves.csv").is_file()
    # no job logs a cost mode: no figure, and none of an earlier run is left
    csv.unlink()
    for job in jobs:
        job.log_path(logs).write_text(
            attempt(job, sb3_table(100, 0.5).replace("cost_mode_fraction", "other"))
        )
    assert curves_script.main(argv) == 0
    assert "(no job logs a cost mode: no figure)" in capsys.readouterr().out
    assert csv.is_file() and not png.exists()
    # no log and no rows for any job: the curves are still written, the diagnostics skipped
    shutil.rmtree(logs / "job_logs")
    csv.unlink()
    assert curves_script.main(argv) == 0
    assert not csv.exists() and (out / "training_curves.csv").is_file()


def test_a_resumed_training_continues_the_tables_of_the_attempt_it_resumed(tmp_path, job):
    from sb3_mpac.protocol import RESUME_LINE

    log = tmp_path / f"{job.key}.log"
    resumed = RESUME_LINE.format(step=4000, path="logs/x/snapshot.pkl") + "\n"
    # killed after its snapshot at 4000: what it printed after it (6000) is replaced by the resumed part
    first = attempt(job, sb3_table(2000, 0.1), sb3_table(4000, 0.2), sb3_table(6000, 0.9), finished=False)
    second = attempt(job, resumed, sb3_table(6000, 0.3), sb3_table(8000, 0.4), finished=False)
    resumed_again = RESUME_LINE.format(step=8000, path="logs/x/snapshot.pkl") + "\n"
    died_loading = attempt(job, "Traceback (most recent call last): ...\n", finished=False)
    third = attempt(job, resumed_again, sb3_table(10000, 0.5))
    log.write_text(attempt(job, sb3_table(2000, 0.7), finished=False) + first + second + died_loading + third)
    rows = job_diagnostics(job, log).query("key == 'train/cost_mode_fraction'")
    # the attempt before the first (a fresh start: its leftovers were removed) is not read, and the one
    # that died while loading the snapshot is walked past
    assert list(zip(rows.timesteps, rows.value, strict=True)) == [
        (2000, 0.1),
        (4000, 0.2),
        (6000, 0.3),
        (8000, 0.4),
        (10000, 0.5),
    ]
