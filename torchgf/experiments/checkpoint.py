"""Checkpoints of learning runs: plain state_dicts, written atomically, read with ``weights_only=True``.

A learning loop calls :meth:`Checkpoint.maybe_save` at the end of each epoch (or every N events)
with everything it needs to continue exactly: the model's and optimizer's state_dicts, the
random generators' states, and what it has recorded so far. Each checkpoint also records what it
belongs to: the run's identity (the composed experiment config, seed, device and threads, see
:func:`torchgf.experiments.run_folder.run_identity`), the torchgf version, the step and the
schedule's length. Re-run in the same run directory with ``resume=true`` and :meth:`load`
refuses, in one line, a checkpoint of another identity or version (naming the differing keys),
one whose step lies outside the schedule, one missing an entry or holding an entry of the wrong
type; :meth:`restore` refuses a state_dict that does not fit, naming the entry. Otherwise the
loop restarts after the last saved step and ends with the same metrics as an uninterrupted run.

A checkpoint is an artifact (:mod:`torchgf.artifacts`): its header holds the key of the run's
identity and the SHA-256 of its content, so a damaged or edited checkpoint (a flipped byte, a
scaled weight) or one holding a NaN is refused in one line before anything is restored from it.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Mapping

import torch

from torchgf.artifacts import ArtifactError, cache_key, load_artifact, save_artifact
from torchgf.experiments.run_folder import RunRefused, identity_difference

log = logging.getLogger("torchgf")

FORMAT = 2  # bumped when the recorded fields change (2: an artifact with its key and content hash)
KIND = "checkpoint"
_RESERVED = ("format", "identity", "torchgf_version", "step", "total_steps")


def _version() -> str:
    import torchgf

    return torchgf.__version__


class Checkpoint:
    """Args:
        path: the checkpoint file (e.g. ``run_dir / "checkpoint.pt"``).
        every: save every ``every`` calls of :meth:`maybe_save` (0: never save).
        resume: whether :meth:`load` returns an existing checkpoint (False: start afresh).
        identity: what the run is (flat ``{key: value}``), recorded in every save and compared on load.
    """

    def __init__(self, path: str | Path, *, every: int = 1, resume: bool = False,
                 identity: Mapping[str, Any] | None = None) -> None:
        if isinstance(every, bool) or not isinstance(every, int) or every < 0:
            raise ValueError(f"checkpoint every must be an int >= 0, got {every!r}")
        self.path = Path(path)
        self.every = int(every)
        self.resume = bool(resume)
        self.identity = dict(identity or {})
        self.total_steps: int | None = None
        self.was_read = False  # whether the experiment looked for a checkpoint (the runner warns if not)

    def _refuse(self, why: str) -> RunRefused:
        return RunRefused(f"cannot resume from {self.path}: {why}")

    def load(self, *, total_steps: int | None = None, entries: Mapping[str, type] | None = None) -> dict[str, Any] | None:
        """The saved state, or None when there is none (or ``resume`` is off).

        Args:
            total_steps: the schedule's length (e.g. epochs); a saved step outside
                ``[1, total_steps]`` is refused, and later saves record it.
            entries: ``{name: type}`` the experiment needs from the checkpoint (e.g.
                ``{"model": dict, "generator": torch.Tensor}``); one missing or of another type is
                refused by name.
        """
        self.was_read = True
        self.total_steps = None if total_steps is None else int(total_steps)
        if not self.resume or not self.path.is_file():
            return None
        try:
            state, _ = load_artifact(self.path, kind=KIND)
        except (ArtifactError, OSError) as exc:  # a checkpoint from elsewhere, damaged, edited or not finite
            why = str(exc).removeprefix(str(self.path)).lstrip(": ")
            raise self._refuse(why if why.startswith(("its ", "state")) else f"it {why}") from None
        missing = [k for k in _RESERVED if k not in state]
        if missing:
            raise self._refuse(f"it lacks {', '.join(missing)} (not a checkpoint of this torchgf)")
        if state["format"] != FORMAT or not isinstance(state["identity"], dict):
            raise self._refuse(f"checkpoint format {state['format']!r}, this torchgf reads format {FORMAT}")
        differences = identity_difference(state["identity"], self.identity)
        if state["torchgf_version"] != _version():
            differences.append(f"torchgf_version {state['torchgf_version']!r} -> {_version()!r}")
        if differences:
            raise self._refuse(f"it belongs to another run ({'; '.join(differences)})")
        step = state["step"]
        if isinstance(step, bool) or not isinstance(step, int) or step < 1:
            raise self._refuse(f"step must be an int >= 1, got {step!r}")
        if self.total_steps is not None and step > self.total_steps:
            raise self._refuse(f"step {step} lies beyond the schedule of {self.total_steps} steps")
        for name, kind in (entries or {}).items():
            if name not in state:
                raise self._refuse(f"it lacks the entry {name!r}")
            if not isinstance(state[name], kind):
                raise self._refuse(f"entry {name!r} is a {type(state[name]).__name__}, expected {kind.__name__}")
        log.info("resuming from %s (step %d of %s)", self.path, step, self.total_steps)
        return state

    def restore(self, target: Any, state: Mapping[str, Any], name: str) -> None:
        """``target.load_state_dict(state[name])`` (``set_state`` for a ``torch.Generator``); a state
        that does not fit is refused by name."""
        load = target.set_state if isinstance(target, torch.Generator) else target.load_state_dict
        try:
            load(state[name])
        except (RuntimeError, KeyError, ValueError, TypeError) as exc:
            first = str(exc).strip().splitlines()
            raise self._refuse(f"entry {name!r} does not fit this run's {type(target).__name__}: "
                               f"{first[0] if first else type(exc).__name__}") from None

    def maybe_save(self, step: int, state: dict[str, Any]) -> bool:
        """Save ``state`` with the checkpoint's record when ``step`` is a multiple of ``every``."""
        if self.every == 0 or step % self.every:
            return False
        clash = [k for k in _RESERVED if k in state]
        if clash:
            raise ValueError(f"checkpoint state may not use the reserved keys {clash}")
        record = {"format": FORMAT, "identity": self.identity, "torchgf_version": _version(),
                  "step": int(step), "total_steps": self.total_steps}
        save_artifact(self.path, {**record, **state}, kind=KIND, key=cache_key(KIND, self.identity))
        return True

    def remove(self) -> None:
        """Delete the checkpoint (a finished run needs it no more)."""
        self.path.unlink(missing_ok=True)
