"""Neural-field operations on 2-D fields of shape ``(B, H, W)``; coordinates are pixels, (x, y).

x is the column index (0 .. W-1, left to right) and y the row index (0 .. H-1, top to bottom),
the convention of image coordinates and of kornia's ``spatial_soft_argmax2d``.

Only shapes and dtypes are checked (no host synchronisation on the forward path): a NaN in a
field or in coordinates gives NaN out (a hard winner-take-all picks a NaN unit as its winner).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor

from torchgf.functional._checks import check_finite, check_floating, check_tensor


class WinnerTakeAllResult(NamedTuple):
    """``winners`` ``(B, H, W)``: 1 at the winner (hard) or the softmax weights (soft);
    ``coords`` ``(B, 2)``: the winner's (x, y) in pixels; ``value`` ``(B,)``: the field there
    (hard) or the field's expectation under the weights (soft)."""

    winners: Tensor
    coords: Tensor
    value: Tensor


def _field_grid(height: int, width: int, *, device=None, dtype=None) -> tuple[Tensor, Tensor]:
    ys = torch.arange(height, device=device, dtype=dtype)
    xs = torch.arange(width, device=device, dtype=dtype)
    return xs, ys


def gaussian_field2d(coords: Tensor, height: int, width: int, sigma: float | Tensor) -> Tensor:
    """A Gaussian bump of peak 1 centred on each ``coords`` (x, y) in pixels.

    Args:
        coords: ``(B, 2)`` centres, (x, y) in pixels.
        height, width: the field's size H, W.
        sigma: the bump's standard deviation in pixels (a float, or ``(B,)``).

    Returns:
        ``(B, H, W)``: ``exp(-((u - x)^2 + (v - y)^2) / (2 sigma^2))`` at column u, row v.
    """
    check_tensor(coords, "coords", ndim=2, last=2, dims="(B, 2)")
    check_floating(coords, "coords")
    if isinstance(sigma, Tensor):
        if sigma.device.type != "meta" and bool((sigma <= 0).any()):
            raise ValueError(f"sigma must be > 0 pixels, got {sigma}")
    elif not sigma > 0:
        raise ValueError(f"sigma must be > 0 pixels, got {sigma}")
    sigma_t = torch.as_tensor(sigma, dtype=coords.dtype, device=coords.device)
    sigma_t = sigma_t.reshape(-1, 1, 1) if sigma_t.ndim else sigma_t
    xs, ys = _field_grid(height, width, device=coords.device, dtype=coords.dtype)
    dx2 = (xs.view(1, 1, width) - coords[:, 0].view(-1, 1, 1)) ** 2
    dy2 = (ys.view(1, height, 1) - coords[:, 1].view(-1, 1, 1)) ** 2
    return torch.exp(-(dx2 + dy2) / (2 * sigma_t**2))


def winner_take_all(field: Tensor, *, mode: str = "hard", temperature: float = 1.0) -> WinnerTakeAllResult:
    """Winner-take-all over each ``(H, W)`` field.

    ``mode="hard"``: exactly one winner per sample, the first maximum in row-major order (ties
    are broken deterministically toward the smallest row, then the smallest column); the output
    field is 1 there and 0 elsewhere. Not differentiable.

    ``mode="soft"``: ``softmax(field / temperature)`` over the H*W units, and the expected
    (x, y) under it; differentiable; a smaller temperature is sharper.

    Args:
        field: ``(B, H, W)`` activities.
    """
    check_tensor(field, "field", ndim=3, dims="(B, H, W)")
    check_floating(field, "field")
    b, h, w = field.shape
    if h * w == 0:
        raise ValueError(f"field must have at least one unit, got shape {tuple(field.shape)}")
    flat = field.reshape(b, h * w)
    if mode == "hard":
        index = flat.argmax(dim=1)  # first maximal value: deterministic ties
        winners = torch.zeros_like(flat).scatter_(1, index[:, None], 1.0).view(b, h, w)
        coords = torch.stack([index % w, index // w], dim=1).to(field.dtype if field.is_floating_point() else torch.float32)
        value = flat.gather(1, index[:, None]).squeeze(1)
        return WinnerTakeAllResult(winners, coords, value)
    if mode == "soft":
        if not temperature > 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        weights = torch.softmax(flat / temperature, dim=1)
        xs, ys = _field_grid(h, w, device=field.device, dtype=field.dtype)
        grid_x = xs.repeat(h)
        grid_y = ys.repeat_interleave(w)
        coords = torch.stack([weights @ grid_x, weights @ grid_y], dim=1)
        value = (weights * flat).sum(dim=1)
        return WinnerTakeAllResult(weights.view(b, h, w), coords, value)
    raise ValueError(f"mode must be 'hard' or 'soft', got {mode!r}")


def mean_field_filter(field: Tensor, kernel_size: int, threshold: float | None = None) -> Tensor:
    """The mean filter over a ``kernel_size`` square (reflecting borders), then, when
    ``threshold`` is given, a binary threshold (``>= threshold`` -> 1, else 0). As in Fig. 7.

    Args:
        field: ``(B, H, W)``.
    Returns:
        ``(B, H, W)``, the filtered field (binary when thresholded).
    """
    import kornia

    check_tensor(field, "field", ndim=3, dims="(B, H, W)")
    check_floating(field, "field")
    if kernel_size < 1 or kernel_size % 2 == 0:
        raise ValueError(f"kernel_size must be an odd positive integer, got {kernel_size}")
    if min(field.shape[1:]) < kernel_size // 2 + 1:
        raise ValueError(f"the field {tuple(field.shape[1:])} is too small for a {kernel_size} mean filter")
    if field.shape[0] == 0:  # an empty batch
        return field.clone()
    smoothed = kornia.filters.box_blur(field[:, None], (kernel_size, kernel_size), border_type="reflect")[:, 0]
    if threshold is None:
        return smoothed
    return (smoothed >= threshold).to(field.dtype)


def gaussian_mask2d(field: Tensor, sigma: float, *, normalize: bool = True) -> Tensor:
    """The paper's Gaussian 2-D mask on the output field (2.2.4.1): a 2-D Gaussian around the
    field's active units, a soft and smooth outline around the arm (the peripersonal space).

    ``out(p) = max_q field(q) exp(-|p - q|^2 / (2 sigma^2))``: every unit is the Gaussian of its
    distance to the nearest (most active) unit of the field, so a binary arm reads 1 along its
    whole length and falls off around it (a convolution, the blur this replaced, read 0.48 at the
    sleeve's ends: the Gaussian's mass there is half outside the arm). The Gaussian is cut at
    3 sigma along each axis (beyond, 0) and is separable, so the max runs as two 1-D passes. With ``normalize``
    each sample is divided by its maximum (a binary field's is already 1).

    Args:
        field: ``(B, H, W)`` non-negative activities.
        sigma: px.
    Returns:
        ``(B, H, W)``.
    """
    check_tensor(field, "field", ndim=3, dims="(B, H, W)")
    check_floating(field, "field")
    if not sigma > 0:
        raise ValueError(f"sigma must be > 0 pixels, got {sigma}")
    if min(field.shape[1:]) < 1:
        raise ValueError(f"field must have at least one unit, got shape {tuple(field.shape)}")
    if field.shape[0] == 0:  # an empty batch
        return field.clone()
    radius = int(3 * sigma)
    offsets = torch.arange(-radius, radius + 1, device=field.device, dtype=field.dtype)
    kernel = torch.exp(-0.5 * (offsets / sigma) ** 2)
    spread = field
    for dim in (2, 1):  # along the width, then the height: max_ij f_ij g(x-i) g(y-j) is separable (g >= 0)
        pad = [0, 0, 0, 0]
        pad[2 * (2 - dim)] = pad[2 * (2 - dim) + 1] = radius
        padded = torch.nn.functional.pad(spread, pad)
        windows = padded.unfold(dim, 2 * radius + 1, 1)  # (B, H, W, k)
        spread = (windows * kernel).amax(-1)
    if normalize:
        peak = spread.flatten(1).amax(dim=1).clamp_min(torch.finfo(spread.dtype).tiny)
        spread = spread / peak.view(-1, 1, 1)
    return spread
