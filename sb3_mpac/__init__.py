"""sb3_mpac: Multi-Perspective Actor-Critic for Stable-Baselines3.

Importing the package registers the Real-World RL Suite environments with Gymnasium
(``gymnasium.make("WalkerWalk-RWRL")``) and exposes the algorithms.
"""

import os
import sys

# Headless Linux (no X display): pick MuJoCo's EGL backend before dm_control is imported, so that
# importing the package does not warn about GLFW. An explicit MUJOCO_GL always wins.
if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

from sb3_mpac import envs  # noqa: E402, F401  (registers the RWRL ids)
from sb3_mpac.common.guard import DivergenceError  # noqa: E402
from sb3_mpac.mpac import CRPO, MPAC, MPO, RAMU, RECOMMENDED_OPTIONS, MPACPaper, VDSafe  # noqa: E402

__all__ = ["CRPO", "MPAC", "MPO", "RAMU", "RECOMMENDED_OPTIONS", "DivergenceError", "MPACPaper", "VDSafe"]

__version__ = "0.1.0"
