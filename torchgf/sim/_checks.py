"""The worlds' integer settings checked where they enter (numbers: :func:`torchgf.functional._numbers.check_number`)."""

from __future__ import annotations


__all__ = ["check_int"]


def check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)
