"""The readout every body-schema model shares (Pugach et al. 2019, 2.2.4): the denoising of the
body schema (Fig. 7), the Gaussian 2-D mask that makes it the peripersonal space, TE (the
target's Gaussian field) and TH (the product of the two, read by winner-take-all).

:class:`PeripersonalReadout` holds no learned state; :class:`~torchgf.models.BodySchema` (one
joint) and :class:`~torchgf.models.MultiJointBodySchema` (several) differ only in HE, the map
from joints and touch to the visual field, and both read it through this module.

Shapes: fields ``(B, H, W)``; pixel coordinates ``(B, 2)`` as (x, y) = (column, row).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import torch
from torch import Tensor, nn

from torchgf._checks import check_number, check_tensor
from torchgf.nn import GaussianField2d, GaussianMask2d, MeanFieldFilter, WinnerTakeAll


class PeripersonalReading(NamedTuple):
    """TH's output for each sample.

    Attributes:
        field: ``(B, H, W)`` the product of the arm's and the target's fields.
        mutual_centre: ``(B, 2)`` px, the winner of ``field``.
        proximity: ``(B,)`` in [0, 1]: ``field``'s amplitude at the mutual centre, 1 on a touch.
        orientation: ``(B, 2)`` px, mutual centre minus target position (toward the arm).
        orientation_rad: ``(B,)`` the angle of ``orientation`` in the image (atan2(dy, dx), y down);
            NaN where there is no direction: the target seen on the arm (the arm field at its
            nearest pixel at its maximum: the paper's "no orientation for maximal activity"; the
            product then peaks on the target) or touching it, the mutual centre on the target, the proximity
            below ``orientation_floor`` (the product field is then only the Gaussians' far tails,
            and its winner no place), or the target not seen. With sub-pixel positions the
            mutual centre lies ``sigma_TE^2 / (sigma_TE^2 + sigma_mask^2)`` (0.14) of the way
            from the target to the arm, under half a pixel within 3.6 px of it: a half-pixel
            cut (the whole-pixel read-out's) would drop every step near the arm.
    """

    field: Tensor
    mutual_centre: Tensor
    proximity: Tensor
    orientation: Tensor
    orientation_rad: Tensor


@dataclass(frozen=True)
class ReadoutSettings:
    """The readout's settings, one value each for every body-schema model
    (``BodySchema(readout=ReadoutSettings(mask_sigma_px=6.0))``; in a config
    ``experiment.model.readout.mask_sigma_px=6``).

    Attributes:
        target_sigma_px: the width of the target's Gaussian field (TE) in TH, px: the product
            of two Gaussians peaks between their centres, closer to the narrower one, so a
            wider TE makes the mutual centre (and so the orientation) move toward the arm.
        mask_sigma_px: the Gaussian 2-D mask around the denoised arm (the peripersonal space's
            reach), px: 10 px is about 7 cm at the arm (the 32 cm sleeve spans about 48 px).
        large_filter, large_threshold, small_filter, small_threshold: the denoising of Fig. 7:
            a mean filter of ``large_filter`` px then a binary threshold at ``large_threshold``
            times the filtered field's maximum, then a mean filter of ``small_filter`` px and a
            threshold at ``small_threshold`` (its input is binary). 7 px for the larger: wider than
            the 6 px gaps between taxel rows the schema is learned at, narrower than the arm.
        orientation_floor: below this proximity no orientation is reported (NaN): 0.01, 1 % of
            a touch, where the arm's and the target's fields barely overlap.
        winner_subpixel: TH's mutual centre read to a sub-pixel position (``"gaussian2d"``, the
            vertex of the 2-D quadratic fitted to the log values of the winner's 3 x 3
            neighbourhood; ``"gaussian"``, two 1-D fits; see :class:`~torchgf.nn.WinnerTakeAll`),
            or ``"none"`` (the whole pixel): a whole-pixel centre 1-2 px from the target gives its
            direction only in 27-45 degree steps, and near an edge of the arm that is not along a
            pixel axis the product's peak is tilted, which the two 1-D fits miss by up to 0.03 px,
            a large angle for a mutual centre 0.3 px from the target.
    """

    target_sigma_px: float = 4.0
    mask_sigma_px: float = 10.0
    large_filter: int = 7
    large_threshold: float = 0.5
    small_filter: int = 3
    small_threshold: float = 0.5
    orientation_floor: float = 0.01
    winner_subpixel: str = "gaussian2d"

    def __post_init__(self) -> None:
        for name in ("large_threshold", "small_threshold", "orientation_floor"):
            check_number(getattr(self, name), name, low=0.0, high=1.0, high_open=True)

    def for_camera_scale(self, scale: float) -> "ReadoutSettings":
        """These settings for a camera ``scale`` times as many pixels across the same field of view:
        the widths in px (``target_sigma_px``, ``mask_sigma_px``) times ``scale``, the filters
        (``large_filter``, ``small_filter``) to the odd size nearest ``scale`` times theirs (ties
        upward), so that each covers the same angle of the view; the thresholds and the floor are
        fractions and stay. ``scale`` 1 returns these settings unchanged."""
        check_number(scale, "scale", low=0.0, low_open=True)
        if scale == 1:
            return self
        return dataclasses.replace(self, target_sigma_px=self.target_sigma_px * scale, mask_sigma_px=self.mask_sigma_px * scale,
                                   large_filter=odd_size(self.large_filter * scale),
                                   small_filter=odd_size(self.small_filter * scale))


def odd_size(size: float) -> int:
    """The odd integer nearest ``size`` (a filter's side, px), ties upward: 14 -> 15, 6 -> 7, 7 -> 7."""
    return 2 * math.floor(size / 2) + 1


class PeripersonalReadout(nn.Module):
    """Denoising, mask, TE and TH over an ``height x width`` visual field.

    Args:
        height, width: the visual field, H x W.
        settings: the :class:`ReadoutSettings`.
    """

    def __init__(self, height: int, width: int, settings: ReadoutSettings = ReadoutSettings()) -> None:
        super().__init__()
        if not isinstance(settings, ReadoutSettings):
            raise TypeError(f"settings must be a ReadoutSettings, got {settings!r}")
        self.settings = settings
        self.height, self.width = int(height), int(width)
        self.target_field_of = GaussianField2d(height, width, settings.target_sigma_px)
        self.mask = GaussianMask2d(settings.mask_sigma_px)
        self.large = MeanFieldFilter(settings.large_filter, threshold=None)
        self.large_threshold = float(settings.large_threshold)
        self.small = MeanFieldFilter(settings.small_filter, threshold=settings.small_threshold)
        self.winner = WinnerTakeAll("hard", subpixel=settings.winner_subpixel)
        self.orientation_floor = float(settings.orientation_floor)

    def denoise(self, field: Tensor) -> Tensor:
        """Fig. 7: the larger mean filter and threshold, then the smaller; a binary ``(B, H, W)``.

        The first threshold is a fraction of each filtered field's maximum (0.5: the half-maximum
        contour, the edge of a blurred silhouette); the second applies to the binary field."""
        smoothed = self.large(field)
        peak = smoothed.flatten(1).amax(1).clamp_min(torch.finfo(field.dtype).tiny).view(-1, 1, 1)
        first = (smoothed >= self.large_threshold * peak).to(field.dtype)
        return self.small(first)

    def peripersonal(self, denoised: Tensor) -> Tensor:
        """The Gaussian 2-D mask over a denoised body schema ``(B, H, W)``: peak 1 on the arm."""
        return self.mask(denoised)

    def target_field(self, target_px: Tensor) -> Tensor:
        """TE: the Gaussian field ``(B, H, W)`` of the target found at ``target_px`` ``(B, 2)``."""
        return self.target_field_of(target_px)

    def relate(self, arm_field: Tensor, target_px: Tensor, touched: Tensor | None = None,
               seen: Tensor | None = None) -> PeripersonalReading:
        """TH from the arm's receptive field ``(B, H, W)`` and the target's position ``(B, 2)`` px.

        ``touched`` ``(B,)`` bool (the skin felt the target: proximity 1); ``seen`` ``(B,)`` bool
        (default all) marks where vision found the target: elsewhere ``target_px`` is ignored (it
        may be NaN), TE is empty, and only a touch gives a proximity. Shapes are checked here;
        devices and dtypes by the model that calls it."""
        dims = f"(B, H={self.height}, W={self.width})"
        check_tensor(arm_field, "arm_field", ndim=3, dims=dims)
        if tuple(arm_field.shape[1:]) != (self.height, self.width):
            raise ValueError(f"arm_field must have shape {dims}, got shape {tuple(arm_field.shape)}")
        check_tensor(target_px, "target_px", ndim=2, last=2, dims=f"(B={arm_field.shape[0]}, 2)")
        if target_px.shape[0] != arm_field.shape[0]:
            raise ValueError(f"target_px must have shape (B={arm_field.shape[0]}, 2), got shape {tuple(target_px.shape)}")
        if seen is None:
            target = self.target_field(target_px.to(arm_field.dtype))
        else:
            check_tensor(seen, "seen", ndim=1, dims=f"(B={arm_field.shape[0]},)")
            if seen.shape[0] != arm_field.shape[0] or seen.dtype != torch.bool:
                raise ValueError(f"seen must have shape (B={arm_field.shape[0]},) and dtype bool, got {tuple(seen.shape)} {seen.dtype}")
            target_px = torch.where(seen[:, None], target_px, torch.zeros_like(target_px))
            target = self.target_field(target_px.to(arm_field.dtype)) * seen.to(arm_field.dtype).view(-1, 1, 1)
        product = arm_field * target
        win = self.winner(product)
        proximity = win.value.clamp(0.0, 1.0)
        directed = torch.ones_like(proximity, dtype=torch.bool)
        if touched is not None:
            proximity = torch.where(touched, torch.ones_like(proximity), proximity)
            directed = ~touched  # a touch is maximal activity: no orientation, as over the arm
        orientation = win.coords - target_px.to(win.coords.dtype)
        angle = torch.atan2(orientation[:, 1], orientation[:, 0])
        directed = directed & (orientation.norm(dim=1) > 0) & ~self._on_the_arm(arm_field, target_px) & (win.value >= self.orientation_floor)
        angle = torch.where(directed, angle, torch.full_like(angle, math.nan))
        return PeripersonalReading(product, win.coords, proximity, orientation, angle)

    def _on_the_arm(self, arm_field: Tensor, target_px: Tensor) -> Tensor:
        """``(B,)`` bool: the arm field at the target's nearest pixel is at its maximum (the target
        seen on the arm: the product then peaks on the target itself, and has no direction)."""
        b = arm_field.shape[0]
        x = torch.nan_to_num(target_px[:, 0]).round().long().clamp(0, self.width - 1)
        y = torch.nan_to_num(target_px[:, 1]).round().long().clamp(0, self.height - 1)
        at = arm_field[torch.arange(b, device=arm_field.device), y, x]
        return at >= arm_field.flatten(1).amax(1)

    def extra_repr(self) -> str:
        return f"field={self.height}x{self.width}, large_threshold={self.large_threshold}, orientation_floor={self.orientation_floor}"
