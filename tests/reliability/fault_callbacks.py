"""Callbacks that inject faults into an ``activeview fit`` (``--trainer.callbacks+=...``)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from lightning.pytorch.callbacks import Callback


class SignalAt(Callback):
    """Sends ``signum`` to this process after batch ``batch`` of epoch ``epoch``."""

    def __init__(self, signum: int, epoch: int, batch: int = 0) -> None:
        self.signum, self.epoch, self.batch = signum, epoch, batch

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if (trainer.current_epoch, batch_idx) == (self.epoch, self.batch):
            os.kill(os.getpid(), signal.Signals(self.signum))


class Beacon(Callback):
    """Writes the epoch of every trained batch to ``path`` (for a killer outside), then waits
    ``delay_s`` so that a signal lands while training."""

    def __init__(self, path: str, delay_s: float = 0.0) -> None:
        self.path, self.delay_s = Path(path), delay_s

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        self.path.write_text(f"{trainer.current_epoch} {trainer.global_step}")
        time.sleep(self.delay_s)
