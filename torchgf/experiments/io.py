"""Atomic result files for runs: JSON metrics (finite numbers only, key-sorted) on top of the
library's atomic writers (:mod:`torchgf.atomic_files`, re-exported here), so that a crashed or interrupted
run leaves no half-written file that looks complete.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from torchgf.atomic_files import atomic_path, atomic_save, atomic_savefig, atomic_torch_save, atomic_write_text

__all__ = ["atomic_path", "atomic_save", "atomic_savefig", "atomic_torch_save", "atomic_write_json",
           "atomic_write_text", "to_jsonable"]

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
