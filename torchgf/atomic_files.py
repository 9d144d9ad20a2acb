"""Atomic files: a crashed or interrupted writer leaves no half-written file that looks complete.

Every writer here writes to a temporary file in the destination's folder, flushes and fsyncs it,
then renames it over the destination (``os.replace`` is atomic on POSIX). A reader therefore sees
either the old complete file, or the new complete file, never a prefix. The library (recordings,
caches) and the run plumbing (metrics as JSON: finite numbers only, key-sorted) share them.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterator

__all__ = ["atomic_path", "atomic_save", "atomic_savefig", "atomic_torch_save", "atomic_write_json",
           "atomic_write_text", "check_readable_file", "check_writable_file", "check_writable_folder", "same_file",
           "to_jsonable"]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def atomic_save(path: str | os.PathLike, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` and move the result onto ``path`` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def atomic_savefig(fig: Any, path: str | os.PathLike, **kwargs: Any) -> Path:
    """``fig.savefig`` through a temporary file (the format comes from ``path``'s suffix)."""
    fmt = kwargs.pop("format", Path(path).suffix.lstrip(".") or "png")
    return atomic_save(path, lambda tmp: fig.savefig(tmp, format=fmt, **kwargs))


def atomic_torch_save(obj: Any, path: str | os.PathLike) -> Path:
    import torch

    return atomic_save(path, lambda tmp: torch.save(obj, tmp))


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):  # torch tensors and numpy arrays/scalars
        return obj.tolist()
    raise TypeError(f"cannot write an object of type {type(obj).__name__} to JSON")


def _check_finite(obj: Any, where: str = "metrics") -> None:
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"{where} is {obj}: metrics must be finite numbers or null")
    if isinstance(obj, dict):
        for k, v in obj.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{where}[{i}]")


def to_jsonable(obj: Any) -> Any:
    """Tensors and numpy values to plain Python lists and numbers (a round trip through JSON)."""
    return json.loads(json.dumps(obj, default=_json_default))


def atomic_write_json(path: str | os.PathLike, obj: Any, *, allow_nan: bool = False) -> Path:
    """Write ``obj`` as indented, key-sorted JSON, atomically. NaN/inf are refused unless allowed."""
    obj = to_jsonable(obj)
    if not allow_nan:
        _check_finite(obj)
    text = json.dumps(obj, indent=2, sort_keys=True, allow_nan=allow_nan) + "\n"
    return atomic_write_text(path, text)
def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path(".")


def check_writable_folder(path: str | os.PathLike, name: str) -> Path:
    """``path`` (``~`` expanded) if it is a folder that can be written, or one that can be made
    (its nearest existing ancestor is a writable folder); else ``ValueError`` naming ``name``.
    Nothing is created."""
    path = Path(path).expanduser()
    existing = _nearest_existing(path)
    if not existing.is_dir():
        what = "is not a folder" if existing == path else f"cannot be made: {existing} is not a folder"
        raise ValueError(f"{name} {str(path)!r} {what}")
    try:  # a probe, not os.access: root passes os.access everywhere, and /proc or a read-only mount refuse writes
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        what = "is not writable" if existing == path else f"cannot be made: {existing} is not writable"
        raise ValueError(f"{name} {str(path)!r} {what} ({exc.strerror or exc})") from None
    return path


def check_writable_file(path: str | os.PathLike, name: str, *, overwrite: bool = True) -> Path:
    """``path`` if a file can be written there (atomically: its folder is writable); an existing
    folder, a non-regular file, or (``overwrite=False``) an existing file is refused by ``name``."""
    path = Path(path).expanduser()
    if os.path.lexists(path):
        if path.is_dir():
            raise ValueError(f"{name} {str(path)!r} is a folder, not a file")
        if not path.is_file():
            raise ValueError(f"{name} {str(path)!r} exists and is not a regular file")
        if not overwrite:
            raise FileExistsError(f"{name} {str(path)!r} exists")
    check_writable_folder(path.parent, f"the folder of {name}")
    return path


def check_readable_file(path: str | os.PathLike, name: str) -> Path:
    """``path`` if it is an existing regular file that can be read, else a one-line error naming ``name``."""
    path = Path(path).expanduser()
    if not os.path.lexists(path) or (path.is_symlink() and not path.exists()):
        raise FileNotFoundError(f"{name} {str(path)!r}: no such file")
    if not path.is_file():
        raise ValueError(f"{name} {str(path)!r} is not a regular file")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{name} {str(path)!r} is not readable")
    return path


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether ``a`` and ``b`` name the same file (after ``~``, links and ``..``; an existing pair by inode)."""
    pa, pb = Path(a).expanduser(), Path(b).expanduser()
    try:
        if pa.exists() and pb.exists():
            return os.path.samefile(pa, pb)
    except OSError:
        pass
    return pa.resolve() == pb.resolve()
