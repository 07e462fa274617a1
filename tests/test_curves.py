"""training_curves.py: the training-time evaluations of a protocol's finished jobs, from known npz files."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg
from script_loader import load_script

from sb3_mpac.evaluation.curves import job_evaluations, method_panels, save_with_legend
from sb3_mpac.protocol import load_protocol

ENV = "CartpoleSwingup-RWRL"
PROTOCOL = {
    "name": "tiny",
    "tasks": [ENV],
    "methods": ["mpo"],
    "seeds": 2,
    "n_timesteps": 200,
    "variants": {"mpac_fixed": {"algo": "mpac", "hyperparams": {"weighting": "fixed"}}},
}
curves_script = load_script("training_curves")


@pytest.fixture
def folders(tmp_path):
    """A protocol of 4 jobs (mpo and mpac_fixed, seeds 0 and 1); 3 finished, each with known evaluations."""
    protocol = tmp_path / "tiny.yml"
    protocol.write_text(yaml.safe_dump(PROTOCOL, sort_keys=False))
    out, logs = tmp_path / "res", tmp_path / "logs"
    (out / "episodes").mkdir(parents=True)
    for i, job in enumerate(load_protocol(protocol).jobs()):
        run = logs / job.key / job.algo / f"{ENV}_1"
        run.mkdir(parents=True)
        # evaluation k of job i: episode returns 10 * i + k + (-1, +1), costs k * 100 and 0
        results = np.array([[10 * i + k - 1, 10 * i + k + 1] for k in range(3)], dtype=float)
        costs = np.array([[100 * k, 0] for k in range(3)], dtype=float)
        np.savez(run / "evaluations.npz", timesteps=np.array([100, 200, 300]), results=results, costs=costs)
        if job.key != "mpac_fixed_CartpoleSwingup-RWRL_seed1":  # the 4th job is unfinished
            (out / "episodes" / f"{job.key}.csv").write_text("algo\n")
    return protocol, out, logs


def test_finished_jobs_evaluations_are_collected_with_their_means_and_plotted(folders, capsys):
    protocol, out, logs = folders
    argv = [str(protocol), "-o", str(out), "-f", str(logs)]
    assert curves_script.main(argv) == 0
    assert "3 of 3 finished jobs" in capsys.readouterr().out
    curves = pd.read_csv(out / "training_curves.csv")
    # jobs in the protocol's order (seed by seed): mpo 0, mpac_fixed 0, mpo 1; the unfinished one is left out
    keys = list(dict.fromkeys(zip(curves.label, curves.seed, strict=True)))
    assert keys == [("mpo", 0), ("mpac_fixed", 0), ("mpo", 1)]
    third = curves[(curves.label == "mpo") & (curves.seed == 1)]  # job index 2
    assert list(third.timesteps) == [100, 200, 300]
    assert list(third["return"]) == pytest.approx([20.0, 21.0, 22.0])
    assert list(third.cost) == pytest.approx([0.0, 50.0, 100.0]) and set(third.episodes) == {2}
    png = out / "training_curves.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_rows_of_jobs_whose_run_folder_is_elsewhere_are_kept_and_a_job_with_neither_is_named(folders, capsys):
    protocol, out, logs = folders
    argv = [str(protocol), "-o", str(out), "-f", str(logs)]
    assert curves_script.main(argv) == 0
    before = pd.read_csv(out / "training_curves.csv")
    # continued on another machine: the first job's run folder is not here, its rows are in the CSV
    shutil.rmtree(logs / "mpo_CartpoleSwingup-RWRL_seed0")
    assert curves_script.main(argv) == 0
    pd.testing.assert_frame_equal(pd.read_csv(out / "training_curves.csv"), before)
    # a newly finished job without its run folder and without rows: listed, the others written
    (out / "episodes" / "mpac_fixed_CartpoleSwingup-RWRL_seed1.csv").write_text("algo\n")
    shutil.rmtree(logs / "mpac_fixed_CartpoleSwingup-RWRL_seed1")
    capsys.readouterr()
    assert curves_script.main(argv) == 0
    printed = capsys.readouterr().out
    assert "3 of 4 finished jobs" in printed
    assert "note: mpac_fixed/CartpoleSwingup-RWRL/seed 1: finished, but no evaluations.npz" in printed
    # ... and written down beside the curves, so that the results folder says which curves it lacks
    missing = pd.read_csv(out / "training_curves_missing.csv")
    assert missing.values.tolist() == [["mpac_fixed", ENV, 1]]
    # once its evaluations are back (the run folder found again), the list goes
    run = logs / "mpac_fixed_CartpoleSwingup-RWRL_seed1" / "mpac" / f"{ENV}_1"
    run.mkdir(parents=True)
    np.savez(run / "evaluations.npz", timesteps=np.array([100]), results=np.array([[1.0, 3.0]]))
    assert curves_script.main(argv) == 0
    assert not (out / "training_curves_missing.csv").exists()
    assert "4 of 4 finished jobs" in capsys.readouterr().out


def test_ambiguous_or_absent_evaluations_are_refused_and_missing_costs_are_nan(folders, capsys):
    protocol, out, logs = folders
    job = load_protocol(protocol).jobs()[0]
    # two Zoo runs in one job folder: which one is the job's would be a guess
    second = logs / job.key / job.algo / f"{ENV}_2"
    second.mkdir()
    shutil.copy(logs / job.key / job.algo / f"{ENV}_1" / "evaluations.npz", second)
    assert curves_script.main([str(protocol), "-o", str(out), "-f", str(logs)]) == 2
    err = capsys.readouterr().err
    assert f"{job.name}: 2 evaluations.npz" in err and f"{ENV}_2" in err
    with pytest.raises(FileNotFoundError, match="no evaluations.npz"):
        job_evaluations(job, logs / "nowhere")
    # an evaluations.npz without costs (not CostEvalCallback's): cost NaN, returns kept
    shutil.rmtree(second)
    np.savez(
        logs / job.key / job.algo / f"{ENV}_1" / "evaluations.npz",
        timesteps=np.array([100]),
        results=np.array([[4.0, 6.0]]),
    )
    frame = job_evaluations(job, logs / job.key)
    assert frame["return"].tolist() == [5.0] and math.isnan(frame["cost"].iloc[0])
    # no finished job at all
    empty = Path(out.parent / "empty")
    (empty / "episodes").mkdir(parents=True)
    assert curves_script.main([str(protocol), "-o", str(empty), "-f", str(logs)]) == 2
    assert "no finished job" in capsys.readouterr().err


@pytest.mark.parametrize("n_methods", [1, 2, 5])
def test_the_figure_title_fits_above_the_panels_and_clear_of_the_legend(n_methods, tmp_path):
    plt, fig, panels = method_panels([f"m{i}" for i in range(n_methods)], 2, 2.2, columns=5)
    (line,) = panels[0][0].plot([0, 1], [0, 1])
    title = "CartpoleSwingup-RWRL: evaluations during training (nominal env, mean over episodes)"
    save_with_legend(plt, fig, [line], ["seed 0"], title, tmp_path / "f.png")
    suptitle, legend = fig._suptitle, fig.legends[0]
    renderer = FigureCanvasAgg(fig).get_renderer()  # the figure is closed once saved
    box, legend_box = suptitle.get_window_extent(renderer), legend.get_window_extent(renderer)
    assert suptitle.get_text().replace("\n", " ") == title
    assert box.x0 >= 0 and box.x1 <= fig.bbox.x1, "the title runs off the figure"
    assert box.x1 <= legend_box.x0 or box.y1 <= legend_box.y0, "the title runs under the legend"
