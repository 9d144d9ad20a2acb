"""Checkpoints of learning runs: plain state_dicts, written atomically, read with ``weights_only=True``.

A learning loop calls :meth:`Checkpoint.save` at the end of each epoch (or every N events) with
everything it needs to continue exactly: the model's and optimizer's state_dicts, the loop
counter, the random generators' states, and what it has recorded so far. Re-run in the same run
directory with ``resume=true`` and the loop restarts after the last saved step and ends with the
same metrics as an uninterrupted run.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import torch

from torchgf.experiments.io import atomic_torch_save

log = logging.getLogger("torchgf")


class Checkpoint:
    """Args:
        path: the checkpoint file (e.g. ``run_dir / "checkpoint.pt"``).
        every: save every ``every`` calls of :meth:`maybe_save` (0: never save).
        resume: whether :meth:`load` returns an existing checkpoint (False: start afresh).
    """

    def __init__(self, path: str | Path, *, every: int = 1, resume: bool = False) -> None:
        if every < 0:
            raise ValueError(f"checkpoint every must be >= 0, got {every}")
        self.path = Path(path)
        self.every = int(every)
        self.resume = bool(resume)

    def load(self) -> dict[str, Any] | None:
        """The saved state, or None when there is none (or ``resume`` is off)."""
        if not self.resume or not self.path.is_file():
            return None
        try:
            state = torch.load(self.path, map_location="cpu", weights_only=True)
        except Exception as exc:  # a checkpoint from elsewhere, or a foreign object in it
            raise ValueError(f"cannot resume from {self.path}: {exc}") from exc
        log.info("resuming from %s (step %s)", self.path, state.get("step"))
        return state

    def maybe_save(self, step: int, state: dict[str, Any]) -> bool:
        """Save ``{"step": step, **state}`` when ``step`` is a multiple of ``every``."""
        if self.every == 0 or step % self.every:
            return False
        atomic_torch_save({"step": int(step), **state}, self.path)
        return True

    def remove(self) -> None:
        """Delete the checkpoint (a finished run needs it no more)."""
        self.path.unlink(missing_ok=True)
