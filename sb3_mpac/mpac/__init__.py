"""MPAC and the paper's baselines (MPO, CRPO, VD-Safe, RAMU) as configurations of it."""

from sb3_mpac.mpac.mpac import MPAC
from sb3_mpac.mpac.policies import MlpPolicy, MPACPolicy
from sb3_mpac.mpac.presets import CRPO, MPO, RAMU, RECOMMENDED_OPTIONS, MPACPaper, VDSafe

__all__ = [
    "CRPO",
    "MPAC",
    "MPO",
    "RAMU",
    "RECOMMENDED_OPTIONS",
    "MPACPaper",
    "MPACPolicy",
    "MlpPolicy",
    "VDSafe",
]
