"""Neural-field Modules over ``(B, H, W)`` fields: a Gaussian bump, winner-take-all, the mean-field
filter of Fig. 7, and the paper's Gaussian 2-D mask. The work is in :mod:`torchgf.functional.fields`."""

from __future__ import annotations

from torch import Tensor, nn

from torchgf.functional.fields import (
    WinnerTakeAllResult,
    gaussian_field2d,
    gaussian_mask2d,
    mean_field_filter,
    winner_take_all,
)


class GaussianField2d(nn.Module):
    """A field of ``height x width`` units with a Gaussian bump (peak 1, ``sigma`` px) at (x, y).

    Shape: ``coords (B, 2)`` (x, y) px -> ``(B, H, W)``.
    """

    def __init__(self, height: int, width: int, sigma: float) -> None:
        super().__init__()
        if height < 1 or width < 1:
            raise ValueError(f"height and width must be >= 1, got {height} x {width}")
        if not sigma > 0:
            raise ValueError(f"sigma must be > 0 pixels, got {sigma}")
        self.height, self.width, self.sigma = int(height), int(width), float(sigma)

    def forward(self, coords: Tensor) -> Tensor:
        return gaussian_field2d(coords, self.height, self.width, self.sigma)

    def extra_repr(self) -> str:
        return f"height={self.height}, width={self.width}, sigma={self.sigma}"


class WinnerTakeAll(nn.Module):
    """Winner-take-all over ``(B, H, W)``: ``mode="hard"`` (one winner, deterministic ties) or
    ``"soft"`` (softmax with ``temperature``). Returns a :class:`WinnerTakeAllResult`
    ``(winners (B, H, W), coords (B, 2) as (x, y) px, value (B,))``."""

    def __init__(self, mode: str = "hard", temperature: float = 1.0) -> None:
        super().__init__()
        if mode not in ("hard", "soft"):
            raise ValueError(f"mode must be 'hard' or 'soft', got {mode!r}")
        if not temperature > 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        self.mode, self.temperature = mode, float(temperature)

    def forward(self, field: Tensor) -> WinnerTakeAllResult:
        return winner_take_all(field, mode=self.mode, temperature=self.temperature)

    def extra_repr(self) -> str:
        return f"mode={self.mode!r}" + (f", temperature={self.temperature}" if self.mode == "soft" else "")


class MeanFieldFilter(nn.Module):
    """The mean filter over a ``kernel_size`` square, then a binary ``threshold`` (Fig. 7).

    The paper denoises twice: a larger filter first (large, tailed noise), then a smaller one;
    chain two of these. Shape: ``(B, H, W)`` -> ``(B, H, W)``.
    """

    def __init__(self, kernel_size: int, threshold: float | None = 0.5) -> None:
        super().__init__()
        if kernel_size < 1 or kernel_size % 2 == 0:
            raise ValueError(f"kernel_size must be an odd positive integer, got {kernel_size}")
        self.kernel_size = int(kernel_size)
        self.threshold = None if threshold is None else float(threshold)

    def forward(self, field: Tensor) -> Tensor:
        return mean_field_filter(field, self.kernel_size, self.threshold)

    def extra_repr(self) -> str:
        return f"kernel_size={self.kernel_size}, threshold={self.threshold}"


class GaussianMask2d(nn.Module):
    """The Gaussian 2-D mask on the output field (2.2.4.1): a 2-D Gaussian of ``sigma`` px around
    the field's active units (each unit: the Gaussian of its distance to the arm, peak 1 along the
    whole arm), the smooth receptive field of the peripersonal space (:func:`gaussian_mask2d`).
    Shape: ``(B, H, W)`` -> ``(B, H, W)``."""

    def __init__(self, sigma: float, normalize: bool = True) -> None:
        super().__init__()
        if not sigma > 0:
            raise ValueError(f"sigma must be > 0 pixels, got {sigma}")
        self.sigma, self.normalize = float(sigma), bool(normalize)

    def forward(self, field: Tensor) -> Tensor:
        return gaussian_mask2d(field, self.sigma, normalize=self.normalize)

    def extra_repr(self) -> str:
        return f"sigma={self.sigma}, normalize={self.normalize}"
