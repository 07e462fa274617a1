"""Write a video of a trained agent from the env's ``rgb_array`` frames (works on a headless machine).

Example::

    python scripts/record_video.py --algo mpac --env CartpoleSwingup-RWRL -f logs -n 1000
    python scripts/record_video.py --algo mpac --env SafePointMass-v0 --load-best -o runs/pointmass.mp4
    python scripts/record_video.py --algo mpo --env WalkerWalk-RWRL --model path/to/WalkerWalk-RWRL.zip

The model is found as ``enjoy.py`` finds it: the latest run folder ``<folder>/<algo>/<env>_<n>``
that holds ``<env>.zip`` (``--exp-id N`` picks run N; ``--load-best``, ``--load-checkpoint STEPS``
and ``--load-last-checkpoint`` pick another file of it), or ``--model PATH`` names a zip. The env
is built with the run's ``env_kwargs`` (``config.yml`` / ``args.yml``, e.g. DR's perturbation),
then ``--env-kwargs key:value ...`` (Python literals), and ``render_mode="rgb_array"``; the run's
``vecnormalize.pkl`` is applied when there is one. The agent acts ``-n`` steps (deterministic
unless ``--stochastic``; a new episode starts when one ends), one frame per step: the state it
acts in. Each finished episode's reward and cost are printed.

Output (``-o``, default ``<run folder>/videos/<model name>.mp4``): an mp4 (H.264) through
``imageio-ffmpeg`` (in the ``zoo`` extra); without it, a GIF next to the asked path, said so (a
GIF merges identical consecutive frames into one longer frame: same duration, fewer frames).
The RWRL envs render with MuJoCo: on a machine without a display ``import sb3_mpac`` picks
``MUJOCO_GL=egl``; set ``MUJOCO_GL=osmesa`` where there is no EGL (CPU rendering, needs OSMesa).
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path
from typing import Any

import numpy as np

VIDEO_SUFFIXES = (".mp4", ".gif")


def ffmpeg_available() -> bool:
    """Whether imageio can write mp4: ``imageio-ffmpeg`` is installed and finds an ffmpeg binary."""
    try:
        import imageio_ffmpeg

        return bool(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception:  # not installed, or no binary for this platform
        return False


def parse_env_kwargs(items: list[str] | None) -> dict[str, Any]:
    """
    ``key:value`` items as a dict, each value a Python literal (a string needs quotes: ``name:"'x'"``).

    :param items: the ``--env-kwargs`` items
    :return: the keyword arguments
    """
    kwargs: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--env-kwargs {item!r}: expected key:value, e.g. --env-kwargs safety_coeff:0.2")
        try:
            kwargs[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            raise ValueError(
                f"--env-kwargs {item}: {value!r} is not a Python literal; a string needs Python quotes "
                f"inside the shell's: {key}:\"'{value}'\""
            ) from None
    return kwargs


def run_env_kwargs(run_folder: Path, env_id: str) -> dict[str, Any]:
    """
    The ``env_kwargs`` a Zoo run trained with: its ``config.yml``'s, replaced by its ``args.yml``'s
    (``--env-kwargs`` of the training command) when set, as ``rl_zoo3.enjoy`` reads them.

    :param run_folder: ``<folder>/<algo>/<env>_<n>``
    :param env_id: the env id (the run's settings are in ``run_folder/<env_id>``)
    :return: the keyword arguments (``{}`` without those files)
    """
    import yaml

    kwargs: dict[str, Any] = {}
    for name in ("config.yml", "args.yml"):
        path = run_folder / env_id / name
        if path.is_file():
            saved = yaml.load(path.read_text(), Loader=yaml.UnsafeLoader) or {}
            if saved.get("env_kwargs"):
                kwargs = dict(saved["env_kwargs"])
    return kwargs


def find_model(
    folder: str | Path,
    algo: str,
    env_id: str,
    exp_id: int = 0,
    load_best: bool = False,
    load_checkpoint: int | None = None,
    load_last_checkpoint: bool = False,
) -> Path:
    """
    The model file of a Zoo run: of run ``exp_id``, or of the latest run folder holding it (``0``).

    :param folder: the log folder
    :param algo: the ``--algo`` name
    :param env_id: the env id
    :param exp_id: the run number, 0 for the latest run with the model
    :param load_best: ``best_model.zip``
    :param load_checkpoint: ``rl_model_<N>_steps.zip``
    :param load_last_checkpoint: the checkpoint with the most steps
    :return: the path of the zip
    """
    from sb3_mpac.zoo import latest_run_with_model, model_file_name

    pattern = model_file_name(env_id, load_best, load_checkpoint, load_last_checkpoint)
    if exp_id == 0:
        exp_id, skipped = latest_run_with_model(folder, algo, env_id, pattern)
        if skipped:
            print(f"Skipping {', '.join(p.name for p in skipped)}: no {pattern} there")
        if exp_id == 0:
            raise FileNotFoundError(
                f"no run folder {folder}/{algo}/{env_id}_<n> holds {pattern}: train one with "
                f"python scripts/train.py --algo {algo} --env {env_id} -f {folder}, or pass --model PATH"
            )
    run = Path(folder) / algo / f"{env_id}_{exp_id}"
    found = sorted(run.glob(pattern), key=lambda p: int(p.stem.split("_")[-2]) if "*" in pattern else 0)
    if not found:
        raise FileNotFoundError(f"{run} holds no {pattern}")
    return found[-1]


def record_video(
    model_path: str | Path,
    algo: str,
    env_id: str,
    output: str | Path,
    n_steps: int = 1000,
    env_kwargs: dict[str, Any] | None = None,
    deterministic: bool = True,
    seed: int = 0,
    fps: int | None = None,
    vecnormalize_path: str | Path | None = None,
    device: str = "cpu",
) -> Path:
    """
    Run a saved model ``n_steps`` steps and write one frame per step (the state it acts in).

    :param model_path: the saved zip
    :param algo: the algo of the zip (one of :data:`sb3_mpac.zoo.ZOO_ALGO_NAMES`)
    :param env_id: the env id
    :param output: ``.mp4`` (needs imageio-ffmpeg, else a ``.gif`` is written instead) or ``.gif``
    :param n_steps: number of steps, i.e. frames
    :param env_kwargs: ``gymnasium.make`` keyword arguments (``render_mode`` is set to ``"rgb_array"``)
    :param deterministic: the policy's mean action
    :param seed: seed of the first reset (later episodes continue the env's generator)
    :param fps: frames per second, default the env's ``metadata["render_fps"]`` (30 if missing)
    :param vecnormalize_path: ``vecnormalize.pkl`` of the run, to normalize observations as in training
    :param device: PyTorch device of the model
    :return: the path written
    """
    import gymnasium as gym
    import imageio

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.zoo import algo_class

    if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 1:
        raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
    output = Path(output)
    if output.suffix not in VIDEO_SUFFIXES:
        raise ValueError(
            f"output {str(output)!r}: the video format comes from the suffix, one of {VIDEO_SUFFIXES}"
        )
    if output.suffix == ".mp4" and not ffmpeg_available():
        output = output.with_suffix(".gif")
        print(f"imageio-ffmpeg is not installed (pip install imageio-ffmpeg): writing a GIF, {output}")
    kwargs = {**(env_kwargs or {}), "render_mode": "rgb_array"}
    try:
        env = gym.make(env_id, **kwargs)
    except TypeError as e:  # an env class without a render_mode argument
        raise ValueError(f"{env_id} draws no rgb_array frames (render_mode='rgb_array': {e})") from None
    if fps is None:
        fps = int(env.metadata.get("render_fps") or 30)
    normalizer = None
    if vecnormalize_path is not None:
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        plain = {k: v for k, v in kwargs.items() if k != "render_mode"}
        normalizer = VecNormalize.load(
            str(vecnormalize_path), DummyVecEnv([lambda: gym.make(env_id, **plain)])
        )
    custom_objects = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0}
    model = algo_class(algo).load(model_path, device=device, custom_objects=custom_objects, buffer_size=1)

    output.parent.mkdir(parents=True, exist_ok=True)
    if output.suffix == ".mp4":
        writer = imageio.get_writer(
            output, fps=fps, codec="libx264", macro_block_size=16, ffmpeg_log_level="error"
        )
        write, frames = writer.append_data, None
    else:
        writer, frames = None, []
        write = frames.append
    obs, _ = env.reset(seed=seed)
    episode_reward = episode_cost = 0.0
    episode = length = 0
    try:
        for _ in range(n_steps):
            try:
                frame = env.render()
            except Exception as e:
                raise RuntimeError(
                    f"{env_id} could not render ({type(e).__name__}: {e}); for MuJoCo envs on a machine "
                    "without a display set MUJOCO_GL=egl (GPU/EGL) or MUJOCO_GL=osmesa (CPU)"
                ) from e
            if frame is None:
                modes = env.metadata.get("render_modes", [])
                raise ValueError(f"{env_id} draws no rgb_array frames (its render modes: {modes})")
            write(np.asarray(frame, dtype=np.uint8))
            policy_obs = normalizer.normalize_obs(obs) if normalizer is not None else obs
            action, _ = model.predict(policy_obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(action)
            episode_reward += float(reward)
            episode_cost += float(info.get("cost", 0.0))
            length += 1
            if terminated or truncated:
                episode += 1
                print(
                    f"Episode {episode}: reward {episode_reward:.2f}, cost {episode_cost:.2f}, "
                    f"length {length}"
                )
                obs, _ = env.reset()
                episode_reward = episode_cost = 0.0
                length = 0
    except BaseException:
        if writer is not None:
            writer.close()
        output.unlink(missing_ok=True)  # no partial video
        raise
    finally:
        env.close()
    if writer is not None:
        writer.close()
    if frames is not None:
        imageio.mimsave(output, frames, duration=1000.0 / fps, loop=0)
    print(f"Wrote {n_steps} frames ({n_steps / fps:.1f} s at {fps} fps) to {output}")
    return output


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and write the video."""
    from sb3_mpac.zoo import ZOO_ALGO_NAMES

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", required=True, choices=ZOO_ALGO_NAMES, help="algo of the trained model")
    parser.add_argument("--env", required=True, help="environment id, e.g. CartpoleSwingup-RWRL")
    parser.add_argument("-f", "--folder", default="logs", help="Zoo log folder (default logs)")
    parser.add_argument(
        "--exp-id", type=int, default=0, help="run number (default 0: the latest with a model)"
    )
    parser.add_argument("--model", help="a saved model zip (instead of -f / --exp-id)")
    parser.add_argument("--load-best", action="store_true", help="best_model.zip of the run")
    parser.add_argument("--load-checkpoint", type=int, metavar="STEPS", help="rl_model_<STEPS>_steps.zip")
    parser.add_argument("--load-last-checkpoint", action="store_true", help="the run's latest checkpoint")
    parser.add_argument("-n", "--n-timesteps", type=int, default=1000, help="steps = frames (default 1000)")
    parser.add_argument("-o", "--output", help="video file, .mp4 or .gif (default <run>/videos/<model>.mp4)")
    parser.add_argument("--fps", type=int, help="frames per second (default the env's render_fps)")
    parser.add_argument("--stochastic", action="store_true", help="sample actions (default: the mean action)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first reset")
    parser.add_argument("--env-kwargs", nargs="+", metavar="KEY:VALUE", help="extra gymnasium.make kwargs")
    parser.add_argument("--device", default="cpu", help="PyTorch device (default cpu)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)

    import sb3_mpac  # noqa: F401  (registers the envs; picks MUJOCO_GL=egl without a display)

    try:
        import gymnasium as gym

        from sb3_mpac.envs import RWRL_IDS

        if args.env not in gym.registry:
            raise ValueError(f"unknown env {args.env!r}: the paper's envs are {', '.join(RWRL_IDS)}")
        if args.n_timesteps < 1:
            raise ValueError(f"-n must be a positive number of steps, got {args.n_timesteps}")
        if args.model is not None:
            model_path = Path(args.model)
            if not model_path.is_file():
                raise FileNotFoundError(f"--model {args.model}: no such file")
        else:
            model_path = find_model(
                args.folder,
                args.algo,
                args.env,
                args.exp_id,
                args.load_best,
                args.load_checkpoint,
                args.load_last_checkpoint,
            )
        run = model_path.parent
        env_kwargs = {**run_env_kwargs(run, args.env), **parse_env_kwargs(args.env_kwargs)}
        stats = run / args.env / "vecnormalize.pkl"
        output = Path(args.output) if args.output else run / "videos" / f"{model_path.stem}.mp4"
        print(f"Loading {model_path}")
        record_video(
            model_path,
            args.algo,
            args.env,
            output,
            n_steps=args.n_timesteps,
            env_kwargs=env_kwargs,
            deterministic=not args.stochastic,
            seed=args.seed,
            fps=args.fps,
            vecnormalize_path=stats if stats.is_file() else None,
            device=args.device,
        )
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
