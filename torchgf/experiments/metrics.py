"""Figures of merit against ground truth: IoU of silhouettes, Spearman correlation, angle errors."""

from __future__ import annotations

import math

import torch
from torch import Tensor


def iou(prediction: Tensor, truth: Tensor) -> float:
    """Intersection over union of two boolean masks of one shape (1.0 when both are empty)."""
    if prediction.shape != truth.shape:
        raise ValueError(f"prediction and truth must have one shape, got {tuple(prediction.shape)} and {tuple(truth.shape)}")
    p, t = prediction.bool(), truth.bool()
    union = int((p | t).sum())
    return 1.0 if union == 0 else int((p & t).sum()) / union


def _ranks(x: Tensor) -> Tensor:
    """Ranks 1..n, ties given their mean rank."""
    order = torch.argsort(x, stable=True)
    ranks = torch.empty_like(x, dtype=torch.float64)
    sorted_x = x[order]
    n = x.numel()
    i = 0
    while i < n:
        j = i
        while j + 1 < n and sorted_x[j + 1] == sorted_x[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def spearman(x: Tensor, y: Tensor) -> float | None:
    """Spearman's rank correlation of two 1-D samples (None with fewer than 3 or a constant one)."""
    x, y = torch.as_tensor(x, dtype=torch.float64).flatten(), torch.as_tensor(y, dtype=torch.float64).flatten()
    if x.numel() != y.numel():
        raise ValueError(f"x and y must have one length, got {x.numel()} and {y.numel()}")
    if x.numel() < 3:
        return None
    rx, ry = _ranks(x), _ranks(y)
    rx, ry = rx - rx.mean(), ry - ry.mean()
    denom = float(rx.norm() * ry.norm())
    return None if denom == 0 else float((rx * ry).sum()) / denom


def angle_between_deg(a: Tensor, b: Tensor) -> Tensor:
    """The unsigned angle between 2-D vectors ``(..., 2)``, degrees in [0, 180]."""
    a, b = torch.as_tensor(a, dtype=torch.float64), torch.as_tensor(b, dtype=torch.float64)
    cos = (a * b).sum(-1) / (a.norm(dim=-1) * b.norm(dim=-1)).clamp_min(1e-12)
    return torch.rad2deg(torch.arccos(cos.clamp(-1.0, 1.0)))


def finite_or_none(value: float | None) -> float | None:
    """A float for JSON: NaN and inf become None."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None
