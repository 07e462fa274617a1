"""Watch a training block: read what it logged, before SB3's logger writes (and clears) it, and show its
progress while it runs."""

from __future__ import annotations

import time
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


class BlockProgress:
    """
    Progress inside one block of updates (``train_freq=3000`` and one update per step: minutes without
    an env step): the SB3 progress bar's postfix moves, and with ``verbose >= 1`` a line is printed,
    both at most every ``model.progress_interval_s`` seconds.
    """

    def __init__(self, model: Any, n_updates: int):
        self.model, self.total, self.done = model, n_updates, 0
        self.start = self.last = time.monotonic()
        self.pbar = getattr(model._progress_bar, "pbar", None)

    def step(self) -> None:
        self.done += 1
        now = time.monotonic()
        if now - self.last < self.model.progress_interval_s or self.done == self.total:
            return
        self.last = now
        rate = self.done / (now - self.start)
        text = f"update {self.done}/{self.total} of this block ({rate:.1f}/s)"
        if self.pbar is not None:
            self.pbar.set_postfix_str(text)
            self.pbar.refresh()
        if self.model.verbose >= 1:
            print(f"{text}, {self.model._n_updates} updates in all", flush=True)

    def close(self) -> None:
        if self.pbar is not None and self.last != self.start:
            self.pbar.set_postfix_str("")
