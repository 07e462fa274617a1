"""Run a trained agent: the RL Zoo's enjoy, with sb3_mpac's algorithms and envs added.

Example::

    python scripts/enjoy.py --algo mpac --env CartpoleSwingup-RWRL -f logs -n 2000
    python scripts/enjoy.py --algo mpac --env SafePointMass-v0 --load-best

Every flag of ``rl_zoo3.enjoy`` works. What changes:

- ``-f`` is ``logs`` by default (the Zoo's ``rl-trained-agents`` would try to download from the
  Hugging Face hub), and ``--gym-packages sb3_mpac`` is added;
- the sb3_mpac envs have no on-screen (``"human"``) rendering, so on them enjoy runs without
  rendering (as with ``--no-render``; it works on a headless machine). To watch the agent, write a
  video: ``python scripts/record_video.py --algo mpac --env CartpoleSwingup-RWRL -f logs``;
- the latest run is the latest run folder that holds the model to load (``<env>.zip``, or
  ``best_model.zip`` with ``--load-best``, a checkpoint with ``--load-checkpoint`` /
  ``--load-last-checkpoint``): folders without it (a run that failed or is still going) are
  skipped, and said so. ``--exp-id N`` picks a run as in the Zoo;
- each episode's cost (the sum of ``info["cost"]``) is printed after its reward, and the mean
  cost after the mean reward (``Mean cost: ... +/- ...``).
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from sb3_mpac.zoo import flag_value, has_flag


def _without_flag(argv: list[str], name: str) -> list[str]:
    """``argv`` without ``name value`` and ``name=value``."""
    out: list[str] = []
    skip = False
    for arg in argv:
        if skip:
            skip = False
        elif arg == name:
            skip = True
        elif not arg.startswith(f"{name}="):
            out.append(arg)
    return out


class VecEpisodeCost(VecEnvWrapper):
    """
    Sums ``info["cost"]`` over each episode of a VecEnv; prints each episode's cost (first env,
    as the Zoo's enjoy prints rewards) and, on ``close``, their mean.

    :param venv: the VecEnv the Zoo's enjoy steps
    :param verbose: 0: print nothing
    """

    def __init__(self, venv: VecEnv, verbose: int = 1) -> None:
        super().__init__(venv)
        self.verbose = verbose
        self.episode_costs: list[float] = []
        self._running = np.zeros(self.num_envs)

    def reset(self) -> Any:
        self._running[:] = 0.0
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        for i, info in enumerate(infos):
            self._running[i] += float(info.get("cost", 0.0))
            if dones[i]:
                if i == 0:
                    self.episode_costs.append(float(self._running[0]))
                    if self.verbose > 0 and self.num_envs == 1:
                        print(f"Episode Cost: {self._running[0]:.2f}")
                self._running[i] = 0.0
        return obs, rewards, dones, infos

    def close(self) -> None:
        if self.verbose > 0 and self.episode_costs:
            print(f"Mean cost: {np.mean(self.episode_costs):.2f} +/- {np.std(self.episode_costs):.2f}")
        self.venv.close()


def _sb3_mpac_env(env_id: str | None) -> bool:
    from sb3_mpac.envs import RWRL_IDS

    return env_id in (*RWRL_IDS, "SafePointMass-v0", "PointMass-v0")


def pick_latest_run(argv: list[str]) -> list[str]:
    """
    ``argv`` with ``--exp-id N`` of the latest run folder holding the model to load, when no run
    (or run 0, the latest) is asked for; raises ``ValueError`` when no run folder holds it.

    :param argv: the enjoy command line (with ``-f``)
    :return: the command line to give the Zoo
    """
    from sb3_mpac.zoo import latest_run_with_model, model_file_name

    exp_id = flag_value(argv, ("--exp-id",))
    folder = flag_value(argv, ("-f", "--folder"))
    algo, env_id = flag_value(argv, ("--algo",)), flag_value(argv, ("--env",))
    if (exp_id is not None and exp_id != "0") or None in (folder, algo, env_id):
        return argv
    if "rl-trained-agents" in folder:  # the Zoo downloads from the hub there
        return argv
    checkpoint = flag_value(argv, ("--load-checkpoint",))
    model_file = model_file_name(
        env_id,
        load_best=has_flag(argv, ("--load-best",)),
        load_checkpoint=int(checkpoint) if checkpoint is not None else None,
        load_last_checkpoint=has_flag(argv, ("--load-last-checkpoint",)),
    )
    number, skipped = latest_run_with_model(folder, algo, env_id, model_file)
    if skipped:
        names = ", ".join(p.name for p in skipped)
        print(f"Skipping {names} in {folder}/{algo}: no {model_file} there (a failed or unfinished run)")
    if number == 0:
        raise ValueError(
            f"no run folder {folder}/{algo}/{env_id}_<n> holds {model_file}: train one with "
            f"python scripts/train.py --algo {algo} --env {env_id} -f {folder}"
        )
    return [*_without_flag(argv, "--exp-id"), "--exp-id", str(number)]


def main(argv: list[str] | None = None) -> int:
    """Run ``rl_zoo3.enjoy.enjoy`` on ``argv`` (default: ``sys.argv[1:]``)."""
    import rl_zoo3.enjoy

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.zoo import run_zoo

    argv = list(sys.argv[1:] if argv is None else argv)
    if not has_flag(argv, ("-f", "--folder")):
        argv += ["-f", "logs"]
    if not has_flag(argv, ("--gym-packages",)):
        argv += ["--gym-packages", "sb3_mpac"]
    env_id = flag_value(argv, ("--env",))
    if _sb3_mpac_env(env_id) and "--no-render" not in argv:
        algo = flag_value(argv, ("--algo",)) or "mpac"
        print(
            f"Running without rendering: {env_id} has no on-screen ('human') rendering. To watch the agent, "
            f"write a video: python scripts/record_video.py --algo {algo} --env {env_id} "
            f"-f {flag_value(argv, ('-f', '--folder'))}"
        )
        argv.append("--no-render")
    try:
        argv = pick_latest_run(argv)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    verbose = int(flag_value(argv, ("--verbose",)) or 1)
    make_env = rl_zoo3.enjoy.create_test_env

    def create_test_env(*args: Any, **kwargs: Any) -> VecEnv:
        return VecEpisodeCost(make_env(*args, **kwargs), verbose=verbose)

    rl_zoo3.enjoy.create_test_env = create_test_env
    try:
        return run_zoo(rl_zoo3.enjoy.enjoy, argv, "enjoy.py")
    finally:
        rl_zoo3.enjoy.create_test_env = make_env


if __name__ == "__main__":
    sys.exit(main())
