"""Input checks shared by the functional forms: one clear error naming the argument."""

from __future__ import annotations

import torch
from torch import Tensor


def check_tensor(x: object, name: str, *, ndim: int | tuple[int, ...] | None = None, last: int | None = None, dims: str = "") -> None:
    if not isinstance(x, Tensor):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(x).__name__}")
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if x.ndim not in allowed:
            raise ValueError(f"{name} must have shape {dims or f'{ndim} dims'}, got shape {tuple(x.shape)}")
    if last is not None and x.shape[-1] != last:
        raise ValueError(f"{name} must have shape {dims or f'(..., {last})'}, got shape {tuple(x.shape)}")


def check_floating(x: Tensor, name: str) -> None:
    if not x.is_floating_point():
        raise TypeError(f"{name} must be a floating-point tensor, got dtype {x.dtype}")


def check_finite(x: Tensor, name: str) -> None:
    """Raise ``ValueError`` if ``x`` holds NaN or inf (skipped while tracing for torch.compile)."""
    if torch.compiler.is_compiling() or not x.is_floating_point() or x.device.type == "meta":
        return  # traced, integral, or data-less (meta) tensors hold no NaN to look for
    if not bool(torch.isfinite(x).all()):
        n_nan = int(torch.isnan(x).sum())
        n_inf = int(torch.isinf(x).sum())
        raise ValueError(f"{name} holds non-finite values ({n_nan} NaN, {n_inf} inf) of {x.numel()}")


def check_same_device(name_a: str, a: Tensor, name_b: str, b: Tensor) -> None:
    if a.device != b.device:
        raise ValueError(f"{name_a} is on {a.device} but {name_b} is on {b.device}; move them to one device")


def check_stream(**named: tuple[Tensor | None, tuple[int, ...]]) -> None:
    """A stream entering a sequence method, checked once: each ``name=(tensor, shape)`` must be a
    tensor of exactly ``shape`` (``-1`` matches any size), then hold finite values; ``None``
    tensors are skipped. All shapes are checked before any value (a host sync each)."""
    for name, (x, shape) in named.items():
        if x is None:
            continue
        check_tensor(x, name, ndim=len(shape), dims=str(shape).replace("-1", "T"))
        if any(want not in (-1, got) for want, got in zip(shape, x.shape)):
            raise ValueError(f"{name} must have shape {str(shape).replace('-1', 'T')}, got shape {tuple(x.shape)}")
    for name, (x, _) in named.items():
        if x is not None:
            check_finite(x, name)
