"""sb3_mpac: Multi-Perspective Actor-Critic for Stable-Baselines3.

Importing the package registers the Real-World RL Suite environments with Gymnasium
(``gymnasium.make("WalkerWalk-RWRL")``) and exposes the algorithms.
"""

from sb3_mpac import envs  # noqa: F401  (registers the RWRL ids)
from sb3_mpac.mpac import CRPO, MPAC, MPO, RAMU, VDSafe

__all__ = ["CRPO", "MPAC", "MPO", "RAMU", "VDSafe"]

__version__ = "0.1.0"
