"""Watch or render a trained agent: the RL Zoo's enjoy, with sb3_mpac's algorithms and envs added.

Example::

    python scripts/enjoy.py --algo mpac --env CartpoleSwingup-RWRL -f logs --deterministic
    MUJOCO_GL=egl python scripts/enjoy.py --algo mpo --env WalkerWalk-RWRL -f logs --no-render -n 2000

Every flag of ``rl_zoo3.enjoy`` works. Two defaults change: ``-f`` is ``logs`` (the Zoo's
``rl-trained-agents`` would try to download from the Hugging Face hub), and
``--gym-packages sb3_mpac`` is added.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Run ``rl_zoo3.enjoy.enjoy`` on ``argv`` (default: ``sys.argv[1:]``)."""
    import rl_zoo3.enjoy

    import sb3_mpac  # noqa: F401  (registers the envs)
    from sb3_mpac.zoo import run_zoo

    argv = list(sys.argv[1:] if argv is None else argv)
    if not any(a in ("-f", "--folder") or a.startswith("--folder=") for a in argv):
        argv += ["-f", "logs"]
    if not any(a == "--gym-packages" or a.startswith("--gym-packages=") for a in argv):
        argv += ["--gym-packages", "sb3_mpac"]
    return run_zoo(rl_zoo3.enjoy.enjoy, argv, "enjoy.py")

if __name__ == "__main__":
    sys.exit(main())
