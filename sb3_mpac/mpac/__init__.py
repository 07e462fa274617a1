"""MPAC and the paper's baselines (MPO, CRPO, VD-Safe, RAMU) as configurations of it."""

from sb3_mpac.mpac.mpac import MPAC
from sb3_mpac.mpac.policies import MlpPolicy, MPACPolicy
from sb3_mpac.mpac.presets import CRPO, MPO, RAMU, MPACPaper, VDSafe

__all__ = ["CRPO", "MPAC", "MPO", "RAMU", "MPACPaper", "MPACPolicy", "MlpPolicy", "VDSafe"]
