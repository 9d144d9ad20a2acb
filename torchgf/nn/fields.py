"""Neural-field Modules over ``(B, H, W)`` fields: a Gaussian bump, winner-take-all, the mean-field
filter of Fig. 7, and the paper's Gaussian 2-D mask. The work is in :mod:`torchgf.functional.fields`."""

from __future__ import annotations


import torch
from torch import Tensor, nn

from torchgf._checks import MAX_IMAGE_SIDE, check_number, check_size
from torchgf.functional.fields import (
    MASK_BOUNDARIES,
    WinnerTakeAllResult,
    gaussian_field2d,
    gaussian_mask2d,
    mean_field_filter,
    winner_take_all,
)


def _positive(name: str, value: float, unit: str = "") -> float:
    """``value`` as a float, refused by name unless it is a finite number > 0."""
    return check_number(value, f"{name}{unit and f' ({unit.strip()})'}", low=0.0, low_open=True)


def _size(name: str, value: int) -> int:
    return check_size(value, name, MAX_IMAGE_SIDE, unit="px")


class GaussianField2d(nn.Module):
    """A field of ``height x width`` units with a Gaussian bump (peak 1, ``sigma`` px) at (x, y).

    Args:
        height, width: the field's size H, W (units).
        sigma: the bump's standard deviation, px.

    Shape: ``coords (B, 2)`` (x, y) px -> ``(B, H, W)``.
    """

    def __init__(self, height: int, width: int, sigma: float) -> None:
        super().__init__()
        self.height, self.width = _size("height", height), _size("width", width)
        self.sigma = _positive("sigma", sigma, " pixels")

    def forward(self, coords: Tensor) -> Tensor:
        return gaussian_field2d(coords, self.height, self.width, self.sigma)

    def extra_repr(self) -> str:
        return f"height={self.height}, width={self.width}, sigma={self.sigma}"


SUBPIXEL_METHODS = ("none", "parabolic", "gaussian", "gaussian2d")


def subpixel_peak(field: Tensor, coords: Tensor, method: str = "gaussian") -> Tensor:
    """The peak of ``field`` ``(B, H, W)`` near its whole-pixel winner ``coords`` ``(B, 2)`` (x, y)
    px, refined along each axis from the winner and its two neighbours ``f(-1), f(0), f(+1)``:
    the vertex of the parabola through them, ``offset = (f(-1) - f(+1)) / (2 (f(-1) - 2 f(0) + f(+1)))``,
    clamped to ``[-1/2, 1/2]`` px. ``method="parabolic"`` fits the values (exact for a paraboloid),
    ``"gaussian"`` their logarithms (exact for a Gaussian bump, the shape of TH's product of two
    Gaussian fields near its peak). An axis keeps the whole pixel where the winner lies on the
    border, the three values are flat, or (gaussian) any of them is not > 0.

    ``method="gaussian2d"`` fits ``a + b x + c y + d x^2 + e x y + f y^2`` to the logarithms of
    the 3 x 3 neighbourhood by least squares and takes its vertex (clamped to ``[-1, 1]`` px per
    axis): exact for any Gaussian bump, also a tilted, elongated one, where the two 1-D fits
    along a row and a column miss the peak by the tilt (TH's product near an edge of the arm at
    30 degrees: 0.03 px, a large angle for a mutual centre 0.3 px from the target). It keeps the
    whole pixel where the neighbourhood crosses the border, holds a value not > 0, or is not
    peaked (the fit's Hessian not negative definite). ``-> (B, 2)`` px."""
    if method not in SUBPIXEL_METHODS:
        raise ValueError(f"method must be one of {SUBPIXEL_METHODS}, got {method!r}")
    if method == "none":
        return coords
    if method == "gaussian2d":
        return _gaussian_peak_2d(field, coords)
    b, h, w = field.shape
    x, y = coords[:, 0].long(), coords[:, 1].long()
    rows = torch.arange(b, device=field.device)
    refined = []
    for axis, (centre, size) in enumerate(((x, w), (y, h))):
        lo, hi = (centre - 1).clamp(0, size - 1), (centre + 1).clamp(0, size - 1)
        at = (lambda c: field[rows, y, c]) if axis == 0 else (lambda r: field[rows, r, x])
        values = torch.stack([at(lo), at(centre), at(hi)])  # (3, B)
        inside = (centre > 0) & (centre < size - 1)
        if method == "gaussian":
            inside = inside & (values > 0).all(0)
            values = torch.log(values.clamp_min(torch.finfo(values.dtype).tiny))
        curvature = values[0] - 2 * values[1] + values[2]
        ok = inside & (curvature < 0)
        offset = (values[0] - values[2]) / (2 * torch.where(ok, curvature, torch.ones_like(curvature)))
        offset = torch.where(ok, offset.clamp(-0.5, 0.5), torch.zeros_like(offset))
        refined.append(coords[:, axis] + offset.to(coords.dtype))
    return torch.stack(refined, dim=1)


def _gaussian_peak_2d(field: Tensor, coords: Tensor) -> Tensor:
    b, h, w = field.shape
    x, y = coords[:, 0].long(), coords[:, 1].long()
    inside = (x > 0) & (x < w - 1) & (y > 0) & (y < h - 1)
    steps = torch.tensor([-1, 0, 1], device=field.device)
    rows = (y[:, None] + steps).clamp(0, h - 1)  # (B, 3)
    cols = (x[:, None] + steps).clamp(0, w - 1)
    patch = field[torch.arange(b, device=field.device)[:, None, None], rows[:, :, None], cols[:, None, :]]  # (B, 3, 3) [dy, dx]
    inside = inside & (patch > 0).flatten(1).all(1)
    v = torch.log(patch.clamp_min(torch.finfo(patch.dtype).tiny))
    d = steps.to(v.dtype)
    dy, dx = d.view(1, 3, 1), d.view(1, 1, 3)
    # least squares on the 3 x 3 grid: the monomials are orthogonal once x^2, y^2 lose their mean 2/3
    bx, cy = (dx * v).sum((1, 2)) / 6, (dy * v).sum((1, 2)) / 6
    exy = (dx * dy * v).sum((1, 2)) / 4
    dxx, fyy = ((dx**2 - 2 / 3) * v).sum((1, 2)) / 2, ((dy**2 - 2 / 3) * v).sum((1, 2)) / 2
    det = 4 * dxx * fyy - exy**2
    ok = inside & (dxx < 0) & (det > 0)
    safe = torch.where(ok, det, torch.ones_like(det))
    off_x = (-bx * 2 * fyy + cy * exy) / safe  # [2d e; e 2f] [x; y] = -[b; c]
    off_y = (-cy * 2 * dxx + bx * exy) / safe
    offset = torch.stack([off_x, off_y], dim=1).clamp(-1.0, 1.0)
    return coords + torch.where(ok[:, None], offset, torch.zeros_like(offset)).to(coords.dtype)


class WinnerTakeAll(nn.Module):
    """Winner-take-all over ``(B, H, W)``.

    Args:
        mode: ``"hard"`` (one winner, deterministic ties) or ``"soft"`` (softmax).
        temperature: the softmax's temperature (``"soft"`` only), in the field's units; smaller
            is sharper.
        subpixel: ``"hard"`` only: ``"none"`` (the whole-pixel winner), or the winner's
            coordinates refined over its 3 x 3 neighbourhood, ``"parabolic"`` or ``"gaussian"``
            (:func:`subpixel_peak`): a whole-pixel winner gives a direction to a target 1-2 px
            away only in steps of 27-45 degrees; ``winners`` and ``value`` stay the whole pixel's.

    Shape: ``(B, H, W)`` -> :class:`WinnerTakeAllResult`
    ``(winners (B, H, W), coords (B, 2) as (x, y) px, value (B,))``.
    """

    def __init__(self, mode: str = "hard", temperature: float = 1.0, subpixel: str = "none") -> None:
        super().__init__()
        if mode not in ("hard", "soft"):
            raise ValueError(f"mode must be 'hard' or 'soft', got {mode!r}")
        if subpixel not in SUBPIXEL_METHODS:
            raise ValueError(f"subpixel must be one of {SUBPIXEL_METHODS}, got {subpixel!r}")
        if subpixel != "none" and mode != "hard":
            raise ValueError(f"subpixel={subpixel!r} refines the hard winner; mode must be 'hard', got {mode!r}")
        self.mode, self.temperature, self.subpixel = mode, _positive("temperature", temperature), subpixel

    def forward(self, field: Tensor) -> WinnerTakeAllResult:
        result = winner_take_all(field, mode=self.mode, temperature=self.temperature)
        if self.subpixel == "none":
            return result
        return result._replace(coords=subpixel_peak(field, result.coords, self.subpixel))

    def extra_repr(self) -> str:
        extra = f", temperature={self.temperature}" if self.mode == "soft" else ""
        extra += f", subpixel={self.subpixel!r}" if self.subpixel != "none" else ""
        return f"mode={self.mode!r}" + extra


class MeanFieldFilter(nn.Module):
    """The mean filter over a ``kernel_size`` square, then a binary ``threshold`` (Fig. 7).

    The paper denoises twice: a larger filter first (large, tailed noise), then a smaller one;
    chain two of these.

    Args:
        kernel_size: the square's side, px (odd).
        threshold: units whose filtered value is ``>= threshold`` become 1, the others 0;
            None: no threshold (the filtered field).

    Shape: ``(B, H, W)`` -> ``(B, H, W)``.
    """

    def __init__(self, kernel_size: int, threshold: float | None = 0.5) -> None:
        super().__init__()
        check_size(kernel_size, "kernel_size", MAX_IMAGE_SIDE, unit="px")
        if kernel_size % 2 == 0:
            raise ValueError(f"kernel_size must be an odd positive integer, got {kernel_size!r}")
        if threshold is not None:
            check_number(threshold, "threshold")
        self.kernel_size = kernel_size
        self.threshold = None if threshold is None else float(threshold)

    def forward(self, field: Tensor) -> Tensor:
        return mean_field_filter(field, self.kernel_size, self.threshold)

    def extra_repr(self) -> str:
        return f"kernel_size={self.kernel_size}, threshold={self.threshold}"


class GaussianMask2d(nn.Module):
    """The Gaussian 2-D mask on the output field (2.2.4.1): a 2-D Gaussian of ``sigma`` px around
    the field's active units (each unit: the Gaussian of its distance to the arm, peak 1 along the
    whole arm), the smooth receptive field of the peripersonal space (:func:`gaussian_mask2d`).

    Args:
        sigma: px.
        normalize: divide each sample by its maximum.
        boundary: ``"contour"``: the distance to the sub-pixel outline of the field's half-maximum
            region; ``"pixels"``: to its nearest pixel (see :func:`gaussian_mask2d`).
        contour_blur: ``"contour"`` only: the Gaussian blur of the region before its outline is
            read, px.

    Shape: ``(B, H, W)`` -> ``(B, H, W)``."""

    def __init__(self, sigma: float, normalize: bool = True, boundary: str = "contour", contour_blur: float = 2.0) -> None:
        super().__init__()
        _positive("sigma", sigma, " pixels")
        if boundary not in MASK_BOUNDARIES:
            raise ValueError(f"boundary must be one of {MASK_BOUNDARIES}, got {boundary!r}")
        check_number(contour_blur, "contour_blur (pixels)", low=0.0)
        if not isinstance(normalize, bool):
            raise TypeError(f"normalize must be a bool, got {normalize!r} (a {type(normalize).__name__})")
        self.sigma, self.normalize = float(sigma), normalize
        self.boundary, self.contour_blur = boundary, float(contour_blur)

    def forward(self, field: Tensor) -> Tensor:
        return gaussian_mask2d(field, self.sigma, normalize=self.normalize, boundary=self.boundary,
                               contour_blur=self.contour_blur)

    def extra_repr(self) -> str:
        extra = f", contour_blur={self.contour_blur}" if self.boundary == "contour" else ""
        return f"sigma={self.sigma}, normalize={self.normalize}, boundary={self.boundary!r}" + extra
