"""The checks an experiment's ``check(cfg, run_dir)`` makes before the run starts (see
:func:`torchgf.experiments.runner.prepare`): plain settings by name, and the paths a run reads and
writes (existence, type, writability), each refused in one line naming the setting.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable

from torchgf.atomic_files import check_readable_file, check_writable_file, check_writable_folder, same_file

__all__ = ["built", "check_cache_dir", "check_fraction", "check_input_file", "check_ints", "check_numbers", "check_output_file"]


def built(name: str, make, *args: Any, **kwargs: Any) -> Any:
    """``make(*args, **kwargs)``, a constructor run to check the config node ``name``: its refusal
    is re-raised as one line naming the node (``experiment.model: mode must be ...``)."""
    try:
        return make(*args, **kwargs)
    except (ValueError, TypeError, LookupError, RuntimeError) as exc:  # RuntimeError: e.g. a GUI without a display
        lines = str(exc).strip().splitlines()
        message = f"{name}: {lines[0] if lines else type(exc).__name__}"
        try:
            named = type(exc)(message)
        except Exception:  # an exception type that takes other arguments
            named = ValueError(message)
        raise named from None


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def check_ints(cfg: Any, names: Iterable[str], low: int = 1, prefix: str = "experiment.") -> None:
    """Each ``cfg.<name>`` an integer >= ``low``."""
    for name in names:
        value = getattr(cfg, name)
        if not _is_int(value) or value < low:
            raise ValueError(f"{prefix}{name} must be an integer >= {low}, got {value!r}")


def check_numbers(cfg: Any, names: Iterable[str], *, low: float | None = None, high: float | None = None,
                  low_open: bool = False, prefix: str = "experiment.") -> None:
    """Each ``cfg.<name>`` a finite number in the range (``low`` excluded with ``low_open``)."""
    for name in names:
        value = getattr(cfg, name)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if ok and low is not None:
            ok = value > low if low_open else value >= low
        if ok and high is not None:
            ok = value <= high
        if not ok:
            lo = "-inf" if low is None else f"{low:g}"
            hi = "inf" if high is None else f"{high:g}"
            raise ValueError(f"{prefix}{name} must be a finite number in {'(' if low_open or low is None else '['}"
                             f"{lo}, {hi}{')' if high is None else ']'}, got {value!r}")


def check_fraction(cfg: Any, names: Iterable[str], prefix: str = "experiment.") -> None:
    """Each ``cfg.<name>`` a probability in [0, 1]."""
    check_numbers(cfg, names, low=0.0, high=1.0, prefix=prefix)


def _in_folder(path: Path, folder: Path | None) -> bool:
    return folder is not None and path.expanduser().resolve().parent == Path(folder).expanduser().resolve()


def check_input_file(value: Any, name: str, run_dir: Path | None = None) -> Path | None:
    """``value`` (None: not given) an existing regular file outside this run's folder (which the run writes)."""
    if value is None:
        return None
    if not isinstance(value, (str, Path)) or not str(value).strip():
        raise ValueError(f"{name} must be a path to a file or null, got {value!r}")
    path = check_readable_file(value, name)
    if _in_folder(path, run_dir):
        raise ValueError(f"{name} {str(path)!r} lies in this run's own folder, which the run writes: copy it elsewhere "
                         "or choose another hydra.run.dir")
    return path


def check_output_file(value: Any, name: str, *, overwrite: bool, overwrite_option: str,
                      inputs: dict[str, Any] | None = None) -> Path | None:
    """``value`` (None: not written) a file that can be written; one that exists is refused unless
    ``overwrite`` (the option ``overwrite_option`` says so), and one that is also an input (in
    ``inputs``, ``{setting: path}``) is always refused."""
    if value is None:
        return None
    if not isinstance(value, (str, Path)) or not str(value).strip():
        raise ValueError(f"{name} must be a path to a file or null, got {value!r}")
    for other, path in (inputs or {}).items():
        if path is not None and same_file(value, path):
            raise ValueError(f"{name} and {other} are the same file {str(path)!r}: the run would replace its own input")
    try:
        return check_writable_file(value, name, overwrite=overwrite)
    except FileExistsError:
        raise FileExistsError(f"{name} {str(Path(value).expanduser())!r} exists: pass {overwrite_option}=true to replace it, "
                              "or choose another path") from None


def check_cache_dir(value: Any, name: str) -> Path | None:
    """``value`` (None: no cache) a folder that exists and can be written, or can be made."""
    if value is None:
        return None
    if not isinstance(value, (str, Path)) or not str(value).strip():
        raise ValueError(f"{name} must be a folder or null (no cache), got {value!r}")
    return check_writable_folder(value, name)
