"""Read what each training block logged, before SB3's logger writes (and clears) it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def on_train_block(model: Any, callback: Callable[[dict[str, float]], None]) -> None:
    """
    Call ``callback`` after each of ``model.train``'s blocks with the ``train/...`` values the block
    logged (``{"train/cost_estimate": ..., "train/phi_task": ...}``). SB3 writes and clears the logger
    when it dumps a log line, which can happen before any callback hook sees the values, so this wraps
    ``model.train`` itself (on the instance; the class is untouched). The values are floats, copied.

    :param model: an SB3 off-policy model (``MPAC`` and its presets, SAC, ...)
    :param callback: called with the block's ``train/...`` values
    """
    train = model.train

    def train_and_report(gradient_steps: int, batch_size: int = 64) -> None:
        train(gradient_steps, batch_size)
        values = model.logger.name_to_value.items()
        callback({key: float(value) for key, value in values if key.startswith("train/")})

    model.train = train_and_report
