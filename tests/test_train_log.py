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

from sb3_mpac.evaluation.train_log import JOB_START, job_diagnostics, parse_sb3_tables
from sb3_mpac.protocol import load_protocol

ENV = "CartpoleSwingup-RWRL"
curves_script = load_script("training_curves")


def sb3_table(steps: int, cost_mode: float, phi: float = 0.5, train: bool = True) -> str:
    """What SB3's stdout logger prints for one dump (its own code, not a copy of its format)."""
    stream = io.StringIO()
    logger = Logger(folder=None, output_formats=[HumanOutputFormat(stream)])
    logger.record("rollout/ep_rew_mean", 123.456)
    logger.record("time/total_timesteps", steps)
    logger.record("time/fps", 1827)
    if train:
        logger.record("train/cost_mode_fraction", cost_mode)
        logger.record("train/phi_task", phi)
        logger.record("train/actor_loss", 0.915)
        logger.record("train/learning_rate", "constant")  # not a number: skipped
        logger.record("train/n_updates", 29000, exclude="tensorboard")
    logger.dump(steps)
    return stream.getvalue()


def job_log(*attempts: str) -> str:
    """A reproduce.py job log: one block per attempt, each opened by its start line."""
    return "".join(
        f"{JOB_START} 2026-12-18T00:00:00: job\n$ python scripts/train.py ...\n{a}" for a in attempts
    )


@pytest.fixture
def job(tmp_path):
    spec = {"name": "tiny", "tasks": [ENV], "methods": ["mpo", "crpo"], "seeds": 1, "n_timesteps": 200}
    (tmp_path / "tiny.yml").write_text(yaml.safe_dump(spec, sort_keys=False))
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
    assert parse_sb3_tables(noise) == []


def test_a_jobs_diagnostics_are_its_last_attempts_kept_keys_of_training_tables(tmp_path, job):
    failed = sb3_table(4000, 0.9) + "KeyboardInterrupt\n"
    last = sb3_table(4000, 0.25) + sb3_table(6000, 0.0, train=False) + sb3_table(8000, 0.5, phi=1.0)
    log = tmp_path / f"{job.key}.log"
    log.write_text(job_log(failed, last))
    rows = job_diagnostics(job, log)
    assert list(rows.columns) == ["label", "env", "seed", "timesteps", "key", "value"]
    assert set(rows.label) == {"crpo"} and set(rows.env) == {ENV} and set(rows.seed) == {0}
    cost_mode = rows[rows.key == "train/cost_mode_fraction"]
    assert list(zip(cost_mode.timesteps, cost_mode.value, strict=True)) == [(4000, 0.25), (8000, 0.5)]
    # the kept keys only (no loss, no fps); the table without a train/ key (6000 steps) is left out
    assert set(rows.key) == {"rollout/ep_rew_mean", "train/cost_mode_fraction", "train/phi_task"}
    assert 6000 not in set(rows.timesteps)
    # a log without start lines (a run by hand) is read whole; a NaN value is dropped, not written
    log.write_text(sb3_table(4000, float("nan")))
    assert "train/cost_mode_fraction" not in set(job_diagnostics(job, log).key)
    log.write_text(job_log(sb3_table(4000, 0.25), "Traceback ...\n"))
    with pytest.raises(ValueError, match="no training table in its last attempt"):
        job_diagnostics(job, log)
    with pytest.raises(FileNotFoundError):
        job_diagnostics(job, tmp_path / "nowhere.log")


def test_training_curves_writes_the_diagnostics_keeps_those_of_jobs_logged_elsewhere(tmp_path, capsys):
    spec = {"name": "tiny", "tasks": [ENV], "methods": ["mpo", "crpo"], "seeds": 1, "n_timesteps": 200}
    protocol = tmp_path / "tiny.yml"
    protocol.write_text(yaml.safe_dump(spec, sort_keys=False))
    out, logs = tmp_path / "res", tmp_path / "logs"
    (out / "episodes").mkdir(parents=True)
    (logs / "job_logs").mkdir(parents=True)
    jobs = load_protocol(protocol).jobs()
    for i, job in enumerate(jobs):
        run = logs / job.key / job.algo / f"{ENV}_1"
        run.mkdir(parents=True)
        np.savez(
            run / "evaluations.npz",
            timesteps=np.array([100]),
            results=np.ones((1, 1)),
            costs=np.zeros((1, 1)),
        )
        (out / "episodes" / f"{job.key}.csv").write_text("algo\n")
        (logs / "job_logs" / f"{job.key}.log").write_text(job_log(sb3_table(100, 0.5 * i)))
    argv = [str(protocol), "-o", str(out), "-f", str(logs)]
    assert curves_script.main(argv) == 0
    printed = capsys.readouterr().out
    assert (
        f"2 of 2 finished jobs -> {out / 'training_diagnostics.csv'}, {out / 'training_diagnostics.png'}"
        in printed
    )
    before = pd.read_csv(out / "training_diagnostics.csv")
    cost_mode = before[before.key == "train/cost_mode_fraction"]
    assert list(zip(cost_mode.label, cost_mode.value, strict=True)) == [("crpo", 0.5), ("mpo", 0.0)]
    assert (out / "training_diagnostics.png").read_bytes()[:4] == b"\x89PNG"
    # continued on another machine: the first job's log is not here, its committed rows stay
    (logs / "job_logs" / f"{jobs[0].key}.log").unlink()
    assert curves_script.main(argv) == 0
    pd.testing.assert_frame_equal(pd.read_csv(out / "training_diagnostics.csv"), before)
    # so does a log without training tables (a protocol trained with verbose 0)
    (logs / "job_logs" / f"{jobs[0].key}.log").write_text(job_log("Using cpu device\n"))
    assert curves_script.main(argv) == 0
    pd.testing.assert_frame_equal(pd.read_csv(out / "training_diagnostics.csv"), before)
    (logs / "job_logs" / f"{jobs[0].key}.log").unlink()
    # ... and with neither log nor rows, the job is named and the others are written
    (out / "training_diagnostics.csv").write_text(before[before.label != jobs[0].label].to_csv(index=False))
    capsys.readouterr()
    assert curves_script.main(argv) == 0
    printed = capsys.readouterr().out
    assert "1 of 2 finished jobs -> " in printed
    assert f"note: {jobs[0].name}: finished, but no job log with training tables under" in printed
    # a diagnostics CSV of other columns is refused, not overwritten
    (out / "training_diagnostics.csv").write_text("a,b\n1,2\n")
    assert curves_script.main(argv) == 2
    assert "has columns ['a', 'b'], expected ['label', 'env', 'seed'" in capsys.readouterr().err
    assert (out / "training_diagnostics.csv").read_text() == "a,b\n1,2\n"
    # no log and no rows for any job: the curves are still written, the diagnostics skipped
    shutil.rmtree(logs / "job_logs")
    (out / "training_diagnostics.csv").unlink()
    assert curves_script.main(argv) == 0
    assert not (out / "training_diagnostics.csv").exists() and (out / "training_curves.csv").is_file()
