"""Neural-field operations on 2-D fields of shape ``(B, H, W)``; coordinates are pixels, (x, y).

x is the column index (0 .. W-1, left to right) and y the row index (0 .. H-1, top to bottom),
the convention of image coordinates and of kornia's ``spatial_soft_argmax2d``.

Only shapes and dtypes are checked (no host synchronisation on the forward path): a NaN in a
field or in coordinates gives NaN out (a hard winner-take-all picks a NaN unit as its winner).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor

from torchgf._checks import MAX_IMAGE_SIDE, check_floating, check_number, check_size, check_tensor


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
    check_size(height, "height", MAX_IMAGE_SIDE, unit="px")
    check_size(width, "width", MAX_IMAGE_SIDE, unit="px")
    if not isinstance(sigma, Tensor):
        check_number(sigma, "sigma (pixels)")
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
        check_number(temperature, "temperature")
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
    check_size(kernel_size, "kernel_size", MAX_IMAGE_SIDE, unit="px")
    if threshold is not None:
        check_number(threshold, "threshold")
    if kernel_size % 2 == 0:
        raise ValueError(f"kernel_size must be an odd positive integer, got {kernel_size}")
    if min(field.shape[1:]) < kernel_size // 2 + 1:
        raise ValueError(f"the field {tuple(field.shape[1:])} is too small for a {kernel_size} mean filter")
    if field.shape[0] == 0:  # an empty batch
        return field.clone()
    smoothed = kornia.filters.box_blur(field[:, None], (kernel_size, kernel_size), border_type="reflect")[:, 0]
    if threshold is None:
        return smoothed
    return (smoothed >= threshold).to(field.dtype)


def contour_segments(field: Tensor, level: float | Tensor) -> tuple[Tensor, Tensor]:
    """The ``level`` contour of each ``(H, W)`` field as line segments (marching squares).

    Along every edge between two neighbouring pixel centres whose values lie on both sides of
    ``level`` (``>= level`` is inside), the crossing point is the linear interpolation between
    them; each cell of four pixel centres joins its crossing points by a segment (a saddle cell,
    four crossings, by two, paired as the cell's mean value says: the bilinear surface's topology).

    Args:
        field: ``(B, H, W)``.
        level: a number, or ``(B,)`` one per sample.

    Returns:
        ``(segments (S, 2, 2), sample (S,))``: each segment's two end points (x, y) px and the
        sample it belongs to (long).
    """
    check_tensor(field, "field", ndim=3, dims="(B, H, W)")
    check_floating(field, "field")
    b, h, w = field.shape
    level_t = torch.as_tensor(level, dtype=field.dtype, device=field.device)
    level_t = level_t.view(-1, 1, 1) if level_t.ndim else level_t
    inside = field >= level_t

    def crossings(lo: Tensor, hi: Tensor, lo_in: Tensor, hi_in: Tensor) -> tuple[Tensor, Tensor]:
        crossed = lo_in != hi_in
        step = torch.where(crossed, hi - lo, torch.ones_like(lo))
        return crossed, ((level_t - lo) / step).clamp(0.0, 1.0)

    across, t_across = crossings(field[:, :, :-1], field[:, :, 1:], inside[:, :, :-1], inside[:, :, 1:])  # (B, H, W-1)
    down, t_down = crossings(field[:, :-1], field[:, 1:], inside[:, :-1], inside[:, 1:])  # (B, H-1, W)
    rows = torch.arange(h - 1, dtype=field.dtype, device=field.device).view(1, -1, 1).expand(b, h - 1, w - 1)
    cols = torch.arange(w - 1, dtype=field.dtype, device=field.device).view(1, 1, -1).expand(b, h - 1, w - 1)
    # a cell's four edges in the order top, right, bottom, left: crossed (B, H-1, W-1, 4), points (..., 4, 2)
    crossed = torch.stack([across[:, :-1], down[:, :, 1:], across[:, 1:], down[:, :, :-1]], dim=-1)
    xs = torch.stack([cols + t_across[:, :-1], cols + 1, cols + t_across[:, 1:], cols], dim=-1)
    ys = torch.stack([rows, rows + t_down[:, :, 1:], rows + 1, rows + t_down[:, :, :-1]], dim=-1)
    points = torch.stack([xs, ys], dim=-1)
    count = crossed.sum(-1)
    # two crossings: one segment between them; four (a saddle): (top, right) + (bottom, left) when the
    # cell's mean is on the side of its top-left corner, else (top, left) + (right, bottom)
    order = torch.argsort((~crossed).to(torch.int8), dim=-1, stable=True)  # the crossed edges first, in order
    first = torch.gather(points, -2, order[..., :2, None].expand(*order.shape[:-1], 2, 2))  # (..., 2, 2)
    centre_in = (field[:, :-1, :-1] + field[:, :-1, 1:] + field[:, 1:, :-1] + field[:, 1:, 1:]) / 4 >= level_t
    paired_top_right = centre_in == inside[:, :-1, :-1]
    saddle_a = torch.where(paired_top_right[..., None, None], points[..., [0, 1], :], points[..., [0, 3], :])
    saddle_b = torch.where(paired_top_right[..., None, None], points[..., [2, 3], :], points[..., [1, 2], :])
    one = torch.where((count == 4)[..., None, None], saddle_a, first)
    sample = torch.arange(b, device=field.device).view(-1, 1, 1).expand(b, h - 1, w - 1)
    keep_one, keep_two = count >= 2, count == 4
    segments = torch.cat([one[keep_one], saddle_b[keep_two]])
    return segments, torch.cat([sample[keep_one], sample[keep_two]])


def distance_to_contour(field: Tensor, level: float | Tensor, *, chunk: int = 4096) -> Tensor:
    """The Euclidean distance, px, from every pixel centre to the ``level`` contour of its field
    (:func:`contour_segments`, linear interpolation between pixel centres): ``(B, H, W)`` -> ``(B, H, W)``,
    inf for a sample without a contour. The contour of a smooth field is a sub-pixel curve, so
    the direction from a point to its nearest contour point varies continuously (a binary
    field's nearest pixel gives it only in the steps of integer pixel offsets).

    Args:
        field: ``(B, H, W)``.
        level: a number, or ``(B,)``.
        chunk: pixels per block of the pixel-to-segment distances (memory: ``chunk x S`` floats).
    """
    b, h, w = field.shape
    segments, sample = contour_segments(field, level)
    out = torch.full((b, h * w), float("inf"), dtype=field.dtype, device=field.device)
    if segments.shape[0] == 0:
        return out.view(b, h, w)
    xs, ys = _field_grid(h, w, device=field.device, dtype=field.dtype)
    pixels = torch.stack([xs.repeat(h), ys.repeat_interleave(w)], dim=1)  # (P, 2)
    start, along = segments[:, 0], segments[:, 1] - segments[:, 0]  # (S, 2)
    length2 = (along * along).sum(-1).clamp_min(torch.finfo(field.dtype).tiny)
    other = sample[None, :] != torch.arange(b, device=field.device)[:, None]  # (B, S): not this sample's
    for lo in range(0, h * w, chunk):
        offset = pixels[lo:lo + chunk, None, :] - start[None]  # (p, S, 2)
        t = ((offset * along[None]).sum(-1) / length2).clamp(0.0, 1.0)
        d = (offset - t[..., None] * along[None]).norm(dim=-1)  # (p, S)
        d = d[None].expand(b, -1, -1).masked_fill(other[:, None, :], float("inf"))
        out[:, lo:lo + chunk] = d.amin(-1)
    return out.view(b, h, w)


MASK_BOUNDARIES = ("contour", "pixels")


def gaussian_mask2d(field: Tensor, sigma: float, *, normalize: bool = True, boundary: str = "contour",
                    contour_blur: float = 2.0) -> Tensor:
    """The paper's Gaussian 2-D mask on the output field (2.2.4.1): a 2-D Gaussian around the
    field's active units, a soft and smooth outline around the arm (the peripersonal space).

    Every unit is the Gaussian of its distance to the arm, so the arm reads 1 along its whole
    length and the mask falls off around it (a convolution, the blur this replaced, read 0.48 at
    the sleeve's ends: the Gaussian's mass there is half outside the arm). Two readings of
    "the distance to the arm":

    - ``boundary="contour"`` (the default): the arm is the region where the field reaches half
      its maximum, its outline read to sub-pixel precision: that region blurred by a Gaussian of
      ``contour_blur`` px and its 0.5 contour (:func:`distance_to_contour`); 1 inside it,
      ``exp(-d^2 / (2 sigma^2))`` outside, 0 beyond ``3 sigma``. The direction from a target to
      the arm then varies continuously: to the nearest arm pixel it comes in the steps of
      integer pixel offsets (about 15 degrees at 3-6 px), the error Exp. 3 measured near the arm.
      Parts of the region the blur leaves below 0.5 (a line thinner than about 2.5 px, such as
      a held tool's) keep the Gaussians of their pixels (``"pixels"``), so every unit of the
      region reads 1. ``contour_blur`` is 2 px: on digitised straight edges at every angle, the direction to the
      nearest contour point from 2-6 px errs by a median of 1.3 degrees (at most 7) against 3.9
      (18) at 1 px and 8.8 (35) unblurred, while an arm about 15 px wide keeps its outline (its
      corners rounded by about 2 px).
    - ``boundary="pixels"``: ``out(p) = max_q field(q) exp(-|p - q|^2 / (2 sigma^2))``, the
      distance to the nearest (most active) pixel, cut at 3 sigma along each axis; separable, so
      the max runs as two 1-D passes. A weighted field keeps its weights.

    With ``normalize`` each sample is divided by its maximum (a binary field's is already 1).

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
    if boundary not in MASK_BOUNDARIES:
        raise ValueError(f"boundary must be one of {MASK_BOUNDARIES}, got {boundary!r}")
    if min(field.shape[1:]) < 1:
        raise ValueError(f"field must have at least one unit, got shape {tuple(field.shape)}")
    if field.shape[0] == 0:  # an empty batch
        return field.clone()
    if boundary == "contour":
        return _contour_mask(field, float(sigma), float(contour_blur))
    spread = _pixel_mask(field, float(sigma))
    if normalize:
        peak = spread.flatten(1).amax(dim=1).clamp_min(torch.finfo(spread.dtype).tiny)
        spread = spread / peak.view(-1, 1, 1)
    return spread


def _pixel_mask(field: Tensor, sigma: float) -> Tensor:
    """``max_q field(q) exp(-|p - q|^2 / (2 sigma^2))``, cut at 3 sigma along each axis."""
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
    return spread


def half_maximum_region(field: Tensor, blur: float = 2.0) -> Tensor:
    """The region where each ``(B, H, W)`` field reaches half its maximum (binary), blurred by a
    Gaussian of ``blur`` px (replicated borders: an arm leaving the image has no outline along
    the border): its 0.5 contour is the sub-pixel outline the contour mask measures distances to
    (:func:`gaussian_mask2d`). ``-> (B, H, W)`` in [0, 1]."""
    return _blurred(_half_maximum(field), blur)


def _half_maximum(field: Tensor) -> Tensor:
    """The binary region where each field reaches half its (positive) maximum."""
    peak = field.flatten(1).amax(1).view(-1, 1, 1)
    return ((field >= 0.5 * peak) & (peak > 0)).to(field.dtype)


def _blurred(region: Tensor, blur: float) -> Tensor:
    if not blur > 0:
        return region
    import kornia

    size = 2 * int(math.ceil(3 * blur)) + 1
    return kornia.filters.gaussian_blur2d(region[:, None], (size, size), (blur, blur), border_type="replicate")[:, 0]


def _contour_mask(field: Tensor, sigma: float, blur: float) -> Tensor:
    if field.device.type == "meta":  # no values, so no outline: only the shape
        return torch.empty_like(field)
    region = _half_maximum(field)
    smooth = _blurred(region, blur)
    inside = smooth >= 0.5
    distance = distance_to_contour(smooth, 0.5)
    mask = torch.exp(-0.5 * (distance / sigma) ** 2).masked_fill(distance > 3 * sigma, 0.0)
    # parts of the region the blur leaves below 0.5 (a line thinner than about 2.5 px, such as a
    # held tool's, or an arm's sharpest corner) keep their pixels' Gaussians: every active unit reads 1
    thin = _pixel_mask(region * (~inside).to(region.dtype), sigma)
    return torch.maximum(torch.where(inside, torch.ones_like(mask), mask), thin)
