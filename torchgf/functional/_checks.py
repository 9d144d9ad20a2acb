"""Deprecated location: the checks live in :mod:`torchgf._checks` (one module, value first, name
second). Kept as a re-export so that code written against this path still imports; the old
``check_same_device(name_a, a, name_b, b)`` order is adapted here."""

from __future__ import annotations

from torch import Tensor

from torchgf._checks import check_finite, check_floating, check_stream, check_tensor
from torchgf._checks import check_same_device as _check_same_device

__all__ = ["check_finite", "check_floating", "check_same_device", "check_stream", "check_tensor"]


def check_same_device(name_a: str, a: Tensor, name_b: str, b: Tensor) -> None:
    _check_same_device(a, name_a, b, name_b)
