"""SIGTERM and SIGINT stop a training run cleanly: a checkpoint, a KILLED run, a non-zero exit.

A scheduler's preemption (SLURM sends SIGTERM) or a Ctrl+C during ``trainer.fit`` only sets a
flag; training stops at the end of the current batch, where the state is consistent, after
saving ``last.ckpt``. The run then ends with :class:`TrainingStopped`, which the CLI reports in
one line and turns into exit status 128 + the signal (143 for SIGTERM, 130 for SIGINT), so a
scheduler or ``activeview reproduce`` never takes a stopped run for a finished one. A second
Ctrl+C interrupts at once.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

import lightning as L
from lightning.pytorch.callbacks import Callback

STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT)


class TrainingStopped(Exception):
    """Training was stopped by a signal; ``exit_code`` is the shell's 128 + signal number."""

    def __init__(self, signum: int, checkpoint: Path | None, epoch: int, step: int) -> None:
        self.signum = signum
        self.checkpoint = checkpoint
        self.exit_code = 128 + signum
        name = signal.Signals(signum).name
        resume = (
            f"resume with --ckpt_path {checkpoint}"
            if checkpoint is not None
            else "no checkpoint was written yet, so start it again"
        )
        super().__init__(f"training stopped by {name} at epoch {epoch}, step {step}: {resume}")


class StopOnSignal(Callback):
    """Stops ``trainer.fit`` at the next batch end after SIGTERM or SIGINT, saving ``checkpoint``.

    Install the handlers around ``trainer.fit`` with :meth:`catching_signals`; Lightning then
    composes its own SIGTERM handler with this one (it also stops its loops on SIGTERM, at
    the points :func:`stopped` accounts for).
    """

    def __init__(self, checkpoint: Path) -> None:
        self.checkpoint = Path(checkpoint)
        self.signum: int | None = None

    @contextmanager
    def catching_signals(self) -> Iterator[None]:
        # Handlers can only be set from the main thread (fits run in threads in some tests).
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        self.signum = None
        previous = {signum: signal.signal(signum, self._receive) for signum in STOP_SIGNALS}
        try:
            yield
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)

    def _receive(self, signum: int, frame: FrameType | None) -> None:
        if signum == signal.SIGINT and self.signum == signal.SIGINT:
            raise KeyboardInterrupt  # the second Ctrl+C: the user will not wait
        if self.signum is None:
            self.signum = signum

    def on_train_batch_end(self, trainer: L.Trainer, *args: Any) -> None:
        # Every rank must agree, or one would wait forever in the others' next collective.
        if trainer.strategy.reduce_boolean_decision(self.signum is not None, all=False):
            trainer.save_checkpoint(self.checkpoint)
            raise stopped(trainer, self)


def stopped(trainer: L.Trainer, callback: StopOnSignal) -> TrainingStopped:
    """The exception for a stopped run: at a batch end (with a fresh checkpoint), or where
    Lightning's own SIGTERM handling stopped the loops (in validation, at an epoch end), when
    ``last.ckpt`` is the one written at the end of the last whole epoch, if any."""
    signum = callback.signum or signal.SIGTERM
    checkpoint = callback.checkpoint if callback.checkpoint.is_file() else None
    return TrainingStopped(signum, checkpoint, trainer.current_epoch, trainer.global_step)


def stop_callback(trainer: L.Trainer) -> StopOnSignal | None:
    return next((c for c in trainer.callbacks if isinstance(c, StopOnSignal)), None)
