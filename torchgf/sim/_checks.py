"""Checks of the worlds' settings where they enter: finite, in range, named in the error."""

from __future__ import annotations

import math

__all__ = ["check_int", "check_number"]


def check_number(name: str, value, low: float | None = None, high: float | None = None, *,
                  open_low: bool = False) -> float:
    v = float(value)
    ok = math.isfinite(v) and (low is None or (v > low if open_low else v >= low)) and (high is None or v <= high)
    if not ok:
        bound = f"{'>' if open_low else '>='} {low}" if low is not None else ""
        bound += (" and " if bound and high is not None else "") + (f"<= {high}" if high is not None else "")
        raise ValueError(f"{name} must be finite{' and ' + bound if bound else ''}, got {value!r}")
    return v


def check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)
