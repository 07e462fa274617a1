"""Real-World RL Suite tasks as Gymnasium environments (work in progress: registration follows)."""

RWRL_IDS: tuple[str, ...] = (
    "CartpoleSwingup-RWRL",
    "WalkerWalk-RWRL",
    "WalkerRun-RWRL",
    "QuadrupedWalk-RWRL",
    "QuadrupedRun-RWRL",
)
