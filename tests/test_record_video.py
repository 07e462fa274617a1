"""scripts/record_video.py: a saved model's rollout written as mp4 (or GIF without ffmpeg), frame by frame."""

from __future__ import annotations

import gymnasium as gym
import imageio
import pytest
import yaml
from script_loader import load_script

from sb3_mpac import MPAC

ENV = "SafePointMass-v0"


@pytest.fixture(scope="module")
def model_zip(tmp_path_factory):
    """A freshly built (untrained) MPAC saved as a Zoo run: logs/mpac/SafePointMass-v0_1/."""
    logs = tmp_path_factory.mktemp("logs")
    run = logs / "mpac" / f"{ENV}_1"
    model = MPAC("MlpPolicy", gym.make(ENV), policy_kwargs=dict(net_arch=[16, 16]), learning_starts=10**6)
    run.mkdir(parents=True)
    model.save(run / ENV)
    return run / f"{ENV}.zip"


def count_frames(path, fps: int = 10) -> int:
    """Frames of an mp4; of a GIF, its duration in frames (Pillow merges identical consecutive frames)."""
    if path.suffix == ".gif":
        from PIL import Image, ImageSequence

        with Image.open(path) as gif:
            duration_ms = sum(frame.info["duration"] for frame in ImageSequence.Iterator(gif))
        return round(duration_ms * fps / 1000)
    with imageio.get_reader(path) as reader:
        return reader.count_frames()


def test_writes_an_mp4_with_one_frame_per_step(model_zip, tmp_path, capsys):
    record = load_script("record_video")
    if not record.ffmpeg_available():
        pytest.skip("imageio-ffmpeg not installed")
    out = tmp_path / "agent.mp4"
    argv = ["--algo", "mpac", "--env", ENV, "--model", str(model_zip), "-n", "25", "-o", str(out)]
    assert record.main(argv) == 0
    assert out.stat().st_size > 0 and count_frames(out) == 25
    first = imageio.v3.imread(out, index=0)
    assert first.shape == (64, 64, 3) and first.std() > 0
    assert f"Wrote 25 frames (2.5 s at 10 fps) to {out}" in capsys.readouterr().out


def test_falls_back_to_a_gif_without_ffmpeg(model_zip, tmp_path, capsys):
    record = load_script("record_video")
    record.ffmpeg_available = lambda: False
    out = str(tmp_path / "a.mp4")
    argv = ["--algo", "mpac", "--env", ENV, "--model", str(model_zip), "-n", "12", "-o", out]
    assert record.main(argv) == 0
    gif = tmp_path / "a.gif"
    assert not (tmp_path / "a.mp4").exists() and count_frames(gif) == 12
    assert "writing a GIF" in capsys.readouterr().out


def test_finds_the_latest_run_and_uses_its_env_kwargs(model_zip, capsys):
    record = load_script("record_video")
    run = model_zip.parent
    logs = run.parent.parent
    (run / ENV).mkdir(exist_ok=True)
    (run / ENV / "config.yml").write_text(yaml.dump({"env_kwargs": {"hazard_radius": 3.0}}))
    (logs / "mpac" / f"{ENV}_2").mkdir()  # a failed run without a model: skipped
    argv = ["--algo", "mpac", "--env", ENV, "-f", str(logs), "-n", "100", "--fps", "25"]
    if not record.ffmpeg_available():
        argv += ["-o", str(run / "videos" / f"{ENV}.gif")]
    assert record.main(argv) == 0
    out = capsys.readouterr().out
    assert f"Skipping {ENV}_2" in out
    assert "Episode 1: reward" in out and "cost 100.00, length 100" in out  # the run's hazard_radius 3
    video = next((run / "videos").glob(f"{ENV}.*"))
    assert count_frames(video, fps=25) == 100


def test_bad_input_is_named(model_zip, tmp_path, capsys):
    record = load_script("record_video")
    base = ["--algo", "mpac", "--env", ENV, "--model", str(model_zip)]
    cases = {
        ("-o", str(tmp_path / "a.avi")): "the video format comes from the suffix, one of ('.mp4', '.gif')",
        ("-n", "0"): "-n must be a positive number of steps, got 0",
        ("--env-kwargs", "hazard_radius:big"): "hazard_radius:\"'big'\"",
    }
    for extra, words in cases.items():
        assert record.main([*base, *extra]) == 2
        assert words in capsys.readouterr().err, extra
    assert record.main(["--algo", "mpac", "--env", ENV, "-f", str(tmp_path)]) == 2
    assert "no run folder" in capsys.readouterr().err
    assert record.main(["--algo", "mpac", "--env", "SafePointMass-v9", "--model", str(model_zip)]) == 2
    assert "unknown env 'SafePointMass-v9'" in capsys.readouterr().err
    pointmass = tmp_path / "pointmass.zip"
    MPAC("MlpPolicy", gym.make("PointMass-v0"), policy_kwargs=dict(net_arch=[8])).save(pointmass)
    assert record.main(["--algo", "mpac", "--env", "PointMass-v0", "--model", str(pointmass), "-n", "3"]) == 2
    assert "PointMass-v0 draws no rgb_array frames" in capsys.readouterr().err
    with pytest.raises(ValueError, match="n_steps must be a positive integer"):
        record.record_video(model_zip, "mpac", ENV, tmp_path / "b.mp4", n_steps=0)


def test_picks_the_checkpoint_asked_for(model_zip, tmp_path, capsys):
    import shutil

    record = load_script("record_video")
    run = tmp_path / "mpac" / f"{ENV}_3"
    run.mkdir(parents=True)
    for steps in (900, 1000, 100):  # 1000 is the last, although "1000" < "900" as text
        shutil.copy(model_zip, run / f"rl_model_{steps}_steps.zip")
    base = ["--algo", "mpac", "--env", ENV, "-f", str(tmp_path), "-n", "2", "-o", str(tmp_path / "v.gif")]
    assert record.main([*base, "--load-last-checkpoint"]) == 0
    assert f"Loading {run / 'rl_model_1000_steps.zip'}" in capsys.readouterr().out
    assert record.main([*base, "--load-checkpoint", "900"]) == 0
    assert f"Loading {run / 'rl_model_900_steps.zip'}" in capsys.readouterr().out
    assert record.main([*base, "--load-best"]) == 2  # no best_model.zip in any run
    assert "best_model.zip" in capsys.readouterr().err
