"""The worlds' integer settings checked where they enter: a re-export of
:func:`torchgf._checks.check_int` with this module's old argument order ``(name, value, low)``
(the one checks module, :mod:`torchgf._checks`, takes the value first)."""

from __future__ import annotations

from torchgf._checks import check_int as _check_int

__all__ = ["check_int"]


def check_int(name: str, value, low: int) -> int:
    return _check_int(value, name, low=low)
