"""A run folder belongs to one run at a time, and a finished result is never overwritten.

:class:`RunFolder` is entered by the runner before anything is written into the folder:

- it takes an exclusive ``fcntl.flock`` on ``run_dir/.lock`` without waiting, so a second run
  into the same folder is refused at once, in one line naming the holder's pid. The kernel
  releases a flock when its process ends in any way (exit, exception, SIGKILL), so a lock cannot
  go stale; the empty ``.lock`` file left behind is harmless and reused. (flock on NFS depends on
  the server; put run folders on a local or lock-aware filesystem.)
- it reads ``run_info.json``, the record of the run that last used the folder (its identity, its
  status, its wall time), and refuses a folder that holds a finished run (a ``metrics.json``), a
  run of another identity (the differing keys named), or an interrupted run with a checkpoint
  when ``resume`` is off (so its progress is not thrown away by accident);
- on :meth:`finish` it marks the run complete and records its wall time beside ``metrics.json``
  (never inside it: metrics.json's bytes stay identical across reruns);
- a run that fails after it began (an exception) is recorded with status ``"failed"`` and its
  error line; a failed run does not tie the folder to its identity, so a corrected rerun (another
  config) may use the folder (a checkpoint it left is still never thrown away unasked).

:func:`check_folder` makes the same checks without the lock and without writing: the runner calls
it before the run starts, so that a refused run leaves no folder behind.

A run's *identity* is the flat ``{dotted key: value}`` of everything that decides its results:
the composed experiment config, the seed, the device and the thread count (a multithreaded sum
may round differently), see :func:`run_identity`.
"""

from __future__ import annotations

import datetime
import errno
import fcntl
import json
import os
import time
from pathlib import Path
from typing import Any

from torchgf.atomic_files import atomic_write_json, atomic_write_text

RUN_INFO = "run_info.json"
LOCK = ".lock"


class RunRefused(ValueError):
    """A run the runner will not start or continue; its message is one line naming the cause."""


def flatten_config(node: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts -> ``{"a.b": value}``; lists and scalars are values."""
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flatten_config(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def run_identity(cfg: Any) -> dict[str, Any]:
    """The flat identity of a composed run config: ``experiment.*``, ``seed``, ``device``, ``threads``."""
    from omegaconf import OmegaConf

    experiment = OmegaConf.to_container(cfg.experiment, resolve=True)
    return {**flatten_config(experiment, "experiment."), "seed": int(cfg.seed), "device": str(cfg.device),
            "threads": cfg.get("threads")}


def identity_difference(saved: dict[str, Any], current: dict[str, Any]) -> list[str]:
    """``["key saved -> current", ...]`` for every key whose value differs (or exists on one side)."""
    missing = object()
    out = []
    for key in sorted(set(saved) | set(current)):
        a, b = saved.get(key, missing), current.get(key, missing)
        if a != b:
            out.append(f"{key} {'(absent)' if a is missing else repr(a)} -> {'(absent)' if b is missing else repr(b)}")
    return out


def _version() -> str:
    import torchgf

    return torchgf.__version__


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def _check_not_in_use(path: Path) -> None:
    """Refuse a folder whose lock another run holds (tried without waiting, released at once;
    nothing is created)."""
    try:
        fd = os.open(path / LOCK, os.O_RDONLY)
    except OSError:
        return  # no lock file: no run has held the folder
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            raise RunRefused(f"run folder {path} is in use by another run (pid {holder}): "
                             "wait for it to end or choose another hydra.run.dir") from None
    finally:
        os.close(fd)


def check_folder(path: str | Path, identity: dict[str, Any], *, resume: bool = False,
                 checkpoint_name: str = "checkpoint.pt", check_lock: bool = True) -> None:
    """Refuse (:class:`RunRefused`) a folder that holds a finished run, a run of another identity
    (unless that run failed), an unreadable record, or an interrupted run with a checkpoint when
    ``resume`` is off; reads only (an absent folder passes)."""
    path = Path(path)
    info_path, metrics_path = path / RUN_INFO, path / "metrics.json"
    if os.path.lexists(path) and not path.is_dir():
        raise RunRefused(f"run folder {path} is not a folder: choose another hydra.run.dir")
    if check_lock:  # (RunFolder holds the lock itself when it checks)
        _check_not_in_use(path)
    if metrics_path.exists():
        raise RunRefused(f"run folder {path} holds a finished run (metrics.json): choose another "
                         "hydra.run.dir, or delete the folder to run it again")
    if not info_path.exists():
        return
    try:
        info = json.loads(info_path.read_text())
        saved = info["identity"]
        if not isinstance(saved, dict):
            raise TypeError("identity is not a mapping")
    except (ValueError, KeyError, TypeError, OSError) as exc:
        raise RunRefused(f"run folder {path} holds an unreadable {RUN_INFO} ({exc}): "
                         "choose another hydra.run.dir") from None
    differences = identity_difference(saved, identity)
    if differences and info.get("status") != "failed":
        raise RunRefused(f"run folder {path} holds a run of another config ({'; '.join(differences)}): "
                         "choose another hydra.run.dir")
    if not resume and (path / checkpoint_name).exists():
        which = "a failed run" if info.get("status") == "failed" else "an interrupted run"
        raise RunRefused(f"run folder {path} holds {which}{'' if differences else ' of this config'} with a "
                         f"checkpoint: pass resume=true to continue it, or delete {checkpoint_name} to start afresh")


class RunFolder:
    """Own ``path`` for one run (a context manager); see the module docstring for the rules.

    Args:
        path: the run folder (created if absent).
        identity: the run's identity, :func:`run_identity`.
        resume: whether the run continues an interrupted run of the same identity.
        checkpoint_name: the checkpoint file an interrupted run leaves in the folder.
    """

    def __init__(self, path: str | Path, identity: dict[str, Any], *, resume: bool = False,
                 checkpoint_name: str = "checkpoint.pt") -> None:
        self.path = Path(path)
        self.identity = dict(identity)
        self.resume = bool(resume)
        self.checkpoint_name = checkpoint_name
        self._fd: int | None = None
        self._started = 0.0
        self._previous: str | None = None  # the run_info.json found on entry, put back if this run is refused
        self.info: dict[str, Any] = {}

    def __enter__(self) -> "RunFolder":
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise RunRefused(f"cannot write the run folder {self.path}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise RunRefused(f"run folder {self.path} is in use by another run (pid {holder}): "
                                 "wait for it to end or choose another hydra.run.dir") from None
            raise
        self._fd = fd
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, str(os.getpid()).encode(), 0)
            self._check()
            info_path = self.path / RUN_INFO
            self._previous = info_path.read_text() if info_path.exists() else None
            self._started = time.perf_counter()
            self.info = {"status": "running", "started_utc": _now(), "pid": os.getpid(), "resumed": self.resume,
                         "torchgf_version": _version(), "identity": self.identity}
            self._write_info()
        except BaseException:
            self._release()
            raise
        return self

    def _check(self) -> None:
        check_folder(self.path, self.identity, resume=self.resume, checkpoint_name=self.checkpoint_name, check_lock=False)

    def _write_info(self) -> None:
        atomic_write_json(self.path / RUN_INFO, self.info)

    def finish(self) -> float:
        """Mark the run complete; returns (and records) its wall time in seconds."""
        wall = time.perf_counter() - self._started
        self.info.update(status="complete", finished_utc=_now(), wall_time_s=round(wall, 3))
        self._write_info()
        return wall

    def _release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None

    def __exit__(self, kind: Any, value: Any, traceback: Any) -> None:
        try:
            if kind is not None and issubclass(kind, Exception) and not issubclass(kind, RunRefused) and self.info:
                lines = str(value).strip().splitlines()  # failed after it began: recorded, the identity not held
                self.info.update(status="failed", finished_utc=_now(),
                                 error=f"{kind.__name__}: {lines[0] if lines else ''}".rstrip(": "))
                self._write_info()
            elif kind is not None and issubclass(kind, RunRefused):  # refused before it began (e.g. its
                info_path = self.path / RUN_INFO                    # checkpoint): the folder's record stays
                if self._previous is None:
                    info_path.unlink(missing_ok=True)
                else:
                    atomic_write_text(info_path, self._previous)
        finally:
            self._release()
