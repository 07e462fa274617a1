"""What a trained model's influence weights are made of (paper Eq. 9-11), along one episode.

Example::

    python scripts/inspect_influence.py --algo mpac --env CartpoleSwingup-RWRL \\
        --model logs/mpac/CartpoleSwingup-RWRL_1/CartpoleSwingup-RWRL.zip
    python scripts/inspect_influence.py ... --states-algo crpo --states-model path/to/crpo.zip

The states are those of one deterministic episode (at most ``-n`` steps, first reset with
``--seed``) of the model itself, or of ``--states-model`` (another policy, e.g. one that moves where
this one rests). At every state, ``component_influence`` of the model gives for each reward component
i the weight phi_i(s) its policy step uses, the action-gradient norm ||grad_a Q_i(s, a)|| that the
influence I_i(s) = phi_i(s) ||grad_a Q_i(s, a)|| is made of, and the head's value Q_i(s, a) (twin
minimum), at a = the model's mean action. Printed: one markdown row per component with their means
over the states (phi also its range) and the component's sum over the episode.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

    from sb3_mpac.mpac import MPAC


def episode_states(policy: BaseAlgorithm, env_id: str, steps: int, seed: int) -> dict[str, Any]:
    """
    One deterministic episode of ``policy`` (at most ``steps``): ``run_episode``'s result with the
    ``states`` the policy acted on; ``vector_return`` holds the reward components' sums (empty when
    the env has none).
    """
    import gymnasium as gym

    from sb3_mpac.evaluation.perturbed import run_episode

    env = gym.make(env_id)
    try:
        return run_episode(policy, env, seed, max_steps=steps, record_states=True)
    finally:
        env.close()


def influence_table(model: MPAC, states: np.ndarray, sums: np.ndarray) -> str:
    """``model.component_influence`` over ``states`` as a markdown table, beside the episode ``sums``."""
    parts = model.component_influence(states)
    names = model.component_names
    lines = [
        "| component | phi mean [min, max] | mean ‖grad_a Q‖ | mean Q | episode sum |",
        "|---|---|---|---|---|",
    ]
    for i, name in enumerate(names):
        phi = parts["phi"][:, i]
        total = f"{sums[i]:.1f}" if len(sums) == len(names) else "-"
        lines.append(
            f"| {name} | {phi.mean():.3f} [{phi.min():.3f}, {phi.max():.3f}] | "
            f"{parts['grad_norm'][:, i].mean():.4f} | {parts['q'][:, i].mean():.1f} | {total} |"
        )
    return "\n".join(lines)


def load_model(algo: str, path: str, device: str) -> MPAC:
    """The model saved at ``path`` by the class behind the Zoo name ``algo``."""
    from sb3_mpac.zoo import algo_class

    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    return algo_class(algo).load(path, device=device)


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``) and print the table."""
    from sb3_mpac.zoo import ZOO_ALGO_NAMES

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", required=True, choices=ZOO_ALGO_NAMES, help="algo of the model probed")
    parser.add_argument("--model", required=True, help="its saved zip")
    parser.add_argument("--env", required=True, help="environment id, e.g. CartpoleSwingup-RWRL")
    parser.add_argument("--states-algo", choices=ZOO_ALGO_NAMES, help="algo of --states-model")
    parser.add_argument("--states-model", help="a zip whose episode gives the states (default --model)")
    parser.add_argument("-n", "--n-timesteps", type=int, default=1000, help="steps at most (default 1000)")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the reset (default 1000)")
    parser.add_argument("--device", default="cpu", help="PyTorch device (default cpu)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)

    import gymnasium as gym

    import sb3_mpac  # noqa: F401  (registers the envs)

    try:
        if args.n_timesteps < 1:
            raise ValueError(f"-n must be a positive number of steps, got {args.n_timesteps}")
        if (args.states_model is None) != (args.states_algo is None):
            raise ValueError("--states-model and --states-algo go together (the class that saved the zip)")
        model = load_model(args.algo, args.model, args.device)
        acting = model
        if args.states_model is not None:
            acting = load_model(args.states_algo, args.states_model, args.device)
        probe = gym.make(args.env)
        env_space = probe.observation_space
        probe.close()
        for name, loaded in (("--model", model), ("--states-model", acting)):
            if loaded.observation_space != env_space:
                raise ValueError(
                    f"{name} observes {loaded.observation_space}, {args.env} gives {env_space}: "
                    "was it trained on another env?"
                )
        episode = episode_states(acting, args.env, args.n_timesteps, args.seed)
    except (ValueError, FileNotFoundError, gym.error.Error) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    whose = "its own" if args.states_model is None else f"{args.states_algo} {args.states_model}'s"
    print(
        f"{args.algo} {args.model} at {whose} {len(episode['states'])} states on {args.env} "
        f"(episode return {episode['return']:.1f}, cost {episode['cost']:.0f}):\n"
    )
    print(influence_table(model, episode["states"], episode["vector_return"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
