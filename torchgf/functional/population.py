"""Population coding: a value becomes the activities of Gaussian-tuned units (the paper: "each
motor angle is discretised in 100 units by population coding with a Gaussian kernel")."""

from __future__ import annotations

import torch
from torch import Tensor

from torchgf._checks import check_number, check_tensor

__all__ = ["population_decode", "population_encode"]


def population_encode(values: Tensor, centers: Tensor, sigma: float, *, low: float, high: float, out_of_range: str = "clamp",
                      truncate: float | None = None) -> Tensor:
    """Gaussian tuning curves: ``exp(-(v - c_k)^2 / (2 sigma^2))``, peak 1.

    Args:
        values: ``()``, ``(B,)`` or ``(B, D)`` values, in the code's units.
        centers: ``(N,)`` preferred values of the units.
        sigma: tuning width, in the values' units.
        low, high: the coded range; values outside it are clamped into it
            (``out_of_range="clamp"``: a NaN value gives a NaN code) or refused with a
            ``ValueError`` (``"error"``: NaN is out of range too; this check reads the values on
            the host, the boundary check of a sensor's angles).
        truncate: if given, units farther than ``truncate`` sigmas from the value are exactly 0
            (a sparse code: 3 sigmas leave 7 units at one spacing's width).
    Returns:
        ``(*values.shape, N)``.
    """
    check_tensor(values, "values", ndim=(0, 1, 2), dims="(), (B,) or (B, D)")
    check_number(sigma, "sigma")
    low, high = check_number(low, "low"), check_number(high, "high")
    if truncate is not None:
        check_number(truncate, "truncate")
    if not sigma > 0:
        raise ValueError(f"sigma must be > 0, got {sigma}")
    if out_of_range == "error":
        outside = ~((values >= low) & (values <= high))
        if not torch.compiler.is_compiling() and bool(outside.any()):
            raise ValueError(f"values must lie in [{low}, {high}] (out_of_range='error'); got e.g. {values[outside].flatten()[0].item():g}")
    elif out_of_range == "clamp":
        values = values.clamp(low, high)
    else:
        raise ValueError(f"out_of_range must be 'clamp' or 'error', got {out_of_range!r}")
    sq = ((values[..., None] - centers) / sigma) ** 2
    activity = torch.exp(-0.5 * sq)
    if truncate is not None:
        activity = torch.where(sq <= truncate**2, activity, torch.zeros_like(activity))
    return activity


def population_decode(activity: Tensor, centers: Tensor, *, method: str = "peak") -> Tensor:
    """Read a value back from a population code.

    ``method="peak"``: the vertex of the parabola through the log-activities of the most active
    unit and its two neighbours; exact for a noise-free Gaussian code, also at the range's edges.
    ``method="mean"``: the centre of mass of the activities (robust to noise, biased toward the
    middle near the edges).

    A code that stands for no value decodes to NaN (no host sync: the check is elementwise): one
    with no activity (no unit above 0) or with a non-finite unit (a NaN unit would otherwise be
    skipped by the peak's argmax and decode to a finite value).

    Args:
        activity: ``(N,)``, ``(B, N)`` or ``(B, D, N)`` non-negative activities.
        centers: ``(N,)`` evenly spaced preferred values.
    Returns:
        ``activity.shape[:-1]``; NaN where the code holds no activity or a non-finite unit.
    """
    check_tensor(activity, "activity", ndim=(1, 2, 3), dims="(N,), (B, N) or (B, D, N)")
    n = centers.shape[0]
    if activity.shape[-1] != n:
        raise ValueError(f"activity must have {n} units in its last dim, got shape {tuple(activity.shape)}")
    if method not in ("peak", "mean"):
        raise ValueError(f"method must be 'peak' or 'mean', got {method!r}")
    if method == "peak" and n < 3:
        raise ValueError(f"method='peak' needs at least 3 units, the code has {n}")
    decoded = _mean_decode(activity, centers) if method == "mean" else _peak_decode(activity, centers)
    meaningful = (activity.amax(-1) > 0) & torch.isfinite(activity).all(-1)
    return torch.where(meaningful, decoded, torch.full_like(decoded, float("nan")))


def _mean_decode(activity: Tensor, centers: Tensor) -> Tensor:
    total = activity.sum(-1).clamp_min(torch.finfo(activity.dtype).tiny)
    return (activity * centers).sum(-1) / total


def _peak_decode(activity: Tensor, centers: Tensor) -> Tensor:
    n = centers.shape[0]
    k = activity.argmax(-1).clamp(1, n - 2)  # the middle of three units
    idx = torch.stack([k - 1, k, k + 1], dim=-1)
    tiny = torch.finfo(activity.dtype).tiny
    logs = activity.gather(-1, idx).clamp_min(tiny).log()
    l0, l1, l2 = logs.unbind(-1)
    spacing = centers[1] - centers[0]
    curvature = l0 - 2 * l1 + l2
    # vertex offset in units of spacing; a flat or convex triple falls back to the middle unit
    safe = curvature < -1e-12
    offset = torch.where(safe, 0.5 * (l0 - l2) / torch.where(safe, curvature, -torch.ones_like(curvature)), torch.zeros_like(l0))
    offset = offset.clamp(-1.5, 1.5)
    return centers[k] + offset * spacing
