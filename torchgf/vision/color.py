"""Colour vision (Pugach et al. 2019, 2.2.4.2): the target in the eye-centred frame (TE).

RGB -> HSV (kornia; hue in radians, 0..2 pi) -> a binary field of the pixels whose hue lies in the
target colour's band and whose saturation and value are high enough -> winner-take-all -> the
target's (x, y) in pixels, around which :class:`torchgf.models.BodySchema` builds the target
field TE (a :class:`torchgf.nn.GaussianField2d`).

Winner-take-all over a binary field would pick the blob's first pixel (row-major), not its
centre; the field is therefore smoothed first by a Gaussian of ``smoothing_sigma`` pixels (about
the blob's radius), whose unique maximum over a compact blob is its centre. That winner is a
whole pixel; the object's centre (the paper's "x and y coordinates of the object's center") is
then read to a sub-pixel position as the centroid of the colour's pixels around it
(``subpixel="centroid"``, the default). The binary field returned is the unsmoothed one.

Images are batch-first ``(B, 3, H, W)`` float RGB in [0, 1]; :func:`image_to_tensor` converts the
simulator's ``(H, W, 3)`` / ``(B, H, W, 3)`` uint8 frames. Coordinates are (x, y) = (column, row) px.
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass
from typing import NamedTuple

import torch
from torch import Tensor

from torchgf._checks import check_finite
from torchgf.functional.fields import winner_take_all

__all__ = [
    "NAMED_COLOURS",
    "ColourBand",
    "TargetLocation",
    "colour_band",
    "colour_mask",
    "colour_pixels",
    "colour_table",
    "image_to_tensor",
    "locate_target",
    "locate_target_in_window",
]


@dataclass(frozen=True)
class ColourBand:
    """A colour to segment: the band ``hue_deg +- hue_tolerance_deg`` (degrees, 0 = red, 120 =
    green, 240 = blue), saturation >= ``min_saturation`` and value >= ``min_value`` (in [0, 1]).
    ``rgb`` (in [0, 1]) is the colour to paint an object that this band finds."""

    name: str
    rgb: tuple[float, float, float]
    hue_deg: float
    hue_tolerance_deg: float = 15.0
    min_saturation: float = 0.5
    min_value: float = 0.15

    def __post_init__(self) -> None:
        if not 0 < self.hue_tolerance_deg <= 180:
            raise ValueError(f"hue_tolerance_deg must be in (0, 180] degrees, got {self.hue_tolerance_deg}")
        for field_name in ("min_saturation", "min_value"):
            if not 0 <= getattr(self, field_name) <= 1:
                raise ValueError(f"{field_name} must be in [0, 1], got {getattr(self, field_name)}")
        if len(self.rgb) != 3 or not all(0 <= c <= 1 for c in self.rgb):
            raise ValueError(f"rgb must be 3 values in [0, 1], got {self.rgb}")


NAMED_COLOURS: dict[str, ColourBand] = {
    band.name: band
    for band in (
        ColourBand("red", (1.0, 0.0, 0.0), 0.0),
        ColourBand("yellow", (1.0, 1.0, 0.0), 60.0),
        ColourBand("green", (0.0, 1.0, 0.0), 120.0),
        ColourBand("cyan", (0.0, 1.0, 1.0), 180.0),
        ColourBand("blue", (0.0, 0.0, 1.0), 240.0),
        ColourBand("magenta", (1.0, 0.0, 1.0), 300.0),
    )
}


def colour_band(colour: str | ColourBand) -> ColourBand:
    """A :class:`ColourBand` from a name in :data:`NAMED_COLOURS` (or the band itself)."""
    if isinstance(colour, ColourBand):
        return colour
    if isinstance(colour, str) and colour.lower() in NAMED_COLOURS:
        return NAMED_COLOURS[colour.lower()]
    raise ValueError(f"unknown colour {colour!r}; known colours: {sorted(NAMED_COLOURS)} (or pass a ColourBand)")


def image_to_tensor(image) -> Tensor:
    """An image as batch-first float RGB ``(B, 3, H, W)`` in [0, 1].

    Accepts ``(H, W, 3)`` or ``(B, H, W, 3)`` uint8 (an alpha channel, 4th, is dropped), as a torch
    tensor or a numpy array; or a float tensor already ``(B, 3, H, W)`` (returned as it is).
    """
    if not isinstance(image, Tensor):
        image = torch.as_tensor(image)
    if image.dtype == torch.uint8:
        if image.ndim == 3:
            image = image[None]
        if image.ndim != 4 or image.shape[-1] not in (3, 4):
            raise ValueError(f"a uint8 image must have shape (H, W, 3) or (B, H, W, 3), got {tuple(image.shape)}")
        # planar (B, 3, H, W) memory: the channel reductions that follow are 5-10x faster on it
        return image[..., :3].permute(0, 3, 1, 2).to(torch.float32, memory_format=torch.contiguous_format).mul_(1.0 / 255.0)
    if image.is_floating_point():
        if image.ndim != 4 or image.shape[1] != 3:
            raise ValueError(f"a float image must have shape (B, 3, H, W), got {tuple(image.shape)}")
        return image
    raise TypeError(f"image must be uint8 (H, W, 3) or float (B, 3, H, W), got dtype {image.dtype}")


def _hue_in_band(hue: Tensor, band: ColourBand) -> Tensor:
    """``hue (...)`` rad in [0, 2 pi) -> ``(...)`` bool: within ``hue_tolerance_deg`` of the band's
    hue on the hue circle."""
    tolerance = math.radians(band.hue_tolerance_deg)
    return torch.remainder(hue - (math.radians(band.hue_deg) - tolerance), 2 * math.pi) <= 2 * tolerance


def colour_pixels(rgb: Tensor, colour: str | ColourBand = "red") -> Tensor:
    """The pixels of ``colour``: ``(K, 3)`` long indices ``(b, row, column)`` into ``(B, H, W)``.

    The HSV conversion is kornia's (``kornia.color.rgb_to_hsv``) and the band test is
    :func:`colour_band`'s, in one of two exact ways:

    - 8-bit frames (the simulator's, ``uint8``): a look-up in :func:`colour_table`, the band test
      of every 8-bit colour through kornia, computed once per colour.
    - float images: saturation and value computed on the whole image exactly as kornia computes
      them (``S = (max - min) / (max + 1e-8)``, ``V = max``), kornia's hue only for the pixels that
      pass the band's saturation and value thresholds (the others cannot be in the band whatever
      their hue).

    Both give the field of converting every pixel with kornia and testing its HSV against the band.

    Args:
        rgb: ``(B, 3, H, W)`` float RGB in [0, 1], or ``(H, W, 3)`` / ``(B, H, W, 3)`` uint8.
    """
    band = colour_band(colour)
    frames = _uint8_frames(rgb)
    if frames is not None:
        return torch.nonzero(_table_lookup(band, frames))
    return _colour_pixels(_checked_image(rgb), band)


def _in_band(hsv: Tensor, band: ColourBand) -> Tensor:
    """``hsv (3, ...)`` (hue rad, saturation, value) -> ``(...)`` bool: inside the band."""
    return _hue_in_band(hsv[0], band) & (hsv[1] >= band.min_saturation) & (hsv[2] >= band.min_value)


@functools.lru_cache(maxsize=8)
def colour_table(colour: str | ColourBand) -> Tensor:
    """Which 8-bit colours are in the band: ``(2**24,)`` bool, indexed by ``r + 256 g + 65536 b``.

    Every 8-bit colour is converted as :func:`image_to_tensor` converts a frame (``/ 255`` in
    float32) and by ``kornia.color.rgb_to_hsv``, then tested against the band. Built once per
    colour and process (about 2 s, 16 MB), then a frame's binary field is one look-up per pixel.
    The colours go through in chunks of 8192, so that every op stays under torch's parallel grain
    (32768 elements) and runs on one thread whatever the caller's thread setting (library code
    leaves ``torch.set_num_threads`` to its caller): on a loaded 2-core machine, two threads built
    the table in chunks of 2**20 several times slower than one (measured).
    """
    import kornia

    band = colour_band(colour)
    table = torch.empty(1 << 24, dtype=torch.bool)
    chunk = 1 << 13
    for start in range(0, 1 << 24, chunk):
        codes = torch.arange(start, start + chunk, dtype=torch.int32)
        channels = torch.stack([codes & 255, (codes >> 8) & 255, codes >> 16]).to(torch.uint8)  # (3, N)
        rgb = channels.to(torch.float32).mul_(1.0 / 255.0)
        table[start:start + chunk] = _in_band(kornia.color.rgb_to_hsv(rgb[:, :, None])[:, :, 0], band)
    return table


def _uint8_frames(image) -> Tensor | None:
    """``(B, H, W, 3)`` uint8 (a view) for an 8-bit image, None for a float one."""
    if isinstance(image, Tensor) and image.is_floating_point():
        return None
    frames = image if isinstance(image, Tensor) else torch.as_tensor(image)
    if frames.dtype != torch.uint8:
        return None
    if frames.ndim == 3:
        frames = frames[None]
    if frames.ndim != 4 or frames.shape[-1] not in (3, 4):
        raise ValueError(f"a uint8 image must have shape (H, W, 3) or (B, H, W, 3), got {tuple(frames.shape)}")
    return frames


def _colour_codes(frames: Tensor) -> Tensor:
    """``(B, H, W, 3 or 4)`` uint8 -> ``(B, H, W)`` int32 colour codes ``r + 256 g + 65536 b``.

    An RGBA buffer (or an RGB view of one, as :meth:`torchgf.sim.JacoSkinWorld.render` returns) is
    read as one int32 per pixel with the alpha byte masked off: no per-channel arithmetic.
    """
    b, h, w, c = frames.shape
    rgba_strides = (h * w * 4, w * 4, 4, 1)
    if sys.byteorder == "little" and frames.device.type == "cpu" and frames.stride() == rgba_strides and frames.storage_offset() % 4 == 0:
        if c == 3 and frames.untyped_storage().nbytes() >= (frames.storage_offset() + b * h * w * 4):
            frames = frames.as_strided((b, h, w, 4), rgba_strides)  # the RGB view's own RGBA buffer
        if frames.shape[-1] == 4:
            return frames.view(torch.int32)[..., 0] & 0xFFFFFF
    padded = torch.zeros(b, h, w, 4, dtype=torch.uint8, device=frames.device)
    padded[..., :3] = frames[..., :3]
    return padded.view(torch.int32)[..., 0] if sys.byteorder == "little" else (padded[..., :3].to(torch.int32) * torch.tensor([1, 256, 65536], dtype=torch.int32)).sum(-1, dtype=torch.int32)


def _table_lookup(band: ColourBand, frames: Tensor) -> Tensor:
    """``(B, H, W, 3+)`` uint8 -> ``(B, H, W)`` bool: each pixel's colour in the band."""
    codes = _colour_codes(frames)
    return colour_table(band).index_select(0, codes.flatten()).view(codes.shape)  # (faster than table[codes])


def _checked_image(rgb) -> Tensor:
    from_uint8 = not (isinstance(rgb, Tensor) and rgb.is_floating_point())
    rgb = image_to_tensor(rgb)
    if not from_uint8:  # a uint8 image is finite by construction
        check_finite(rgb, "rgb")
    return rgb


def _colour_pixels(rgb: Tensor, band: ColourBand) -> Tensor:
    import kornia

    largest, smallest = rgb.amax(dim=1), rgb.amin(dim=1)  # (faster than aminmax here)
    # saturation and value exactly as kornia.color.rgb_to_hsv computes them (eps = 1e-8)
    saturation = (largest - smallest).div_(largest + 1e-8)
    candidates = torch.nonzero((saturation >= band.min_saturation).logical_and_(largest >= band.min_value))
    if candidates.shape[0] == 0:
        return candidates
    b, row, column = candidates.unbind(dim=1)
    values = rgb[b, :, row, column].T  # (3, K)
    hue = kornia.color.rgb_to_hsv(values[:, :, None])[0, :, 0]  # kornia wants (3, H, W): here (3, K, 1)
    return candidates[_hue_in_band(hue, band)]


def colour_mask(rgb: Tensor, colour: str | ColourBand = "red") -> Tensor:
    """The binary field of the pixels of ``colour`` (RGB -> HSV by kornia -> hue/saturation/value
    band; see :func:`colour_pixels` for how).

    Args:
        rgb: ``(B, 3, H, W)`` float RGB in [0, 1], or ``(H, W, 3)`` / ``(B, H, W, 3)`` uint8.
        colour: a name in :data:`NAMED_COLOURS` or a :class:`ColourBand`.

    Returns:
        ``(B, H, W)`` float, 1 on the colour's pixels and 0 elsewhere.
    """
    band = colour_band(colour)
    frames = _uint8_frames(rgb)
    if frames is not None:
        return _table_lookup(band, frames).to(torch.float32)
    rgb = _checked_image(rgb)
    return _field_from_pixels(_colour_pixels(rgb, band), rgb)


def _field_from_pixels(pixels: Tensor, rgb: Tensor) -> Tensor:
    b, _, h, w = rgb.shape
    field = torch.zeros(b, h, w, dtype=rgb.dtype, device=rgb.device)
    if pixels.shape[0]:
        field[pixels[:, 0], pixels[:, 1], pixels[:, 2]] = 1.0
    return field


class TargetLocation(NamedTuple):
    """``coords`` ``(B, 2)``: the target's (x, y) px (the centroid of the colour's pixels around
    the winner of the smoothed field, or that winner; NaN where not found); ``field`` ``(B, H, W)``: the binary colour field; ``found`` ``(B,)`` bool: at
    least one pixel of the colour; ``area`` ``(B,)``: the number of such pixels."""

    coords: Tensor
    field: Tensor
    found: Tensor
    area: Tensor


@functools.lru_cache(maxsize=16)
def _gaussian_taps(sigma: float, dtype: torch.dtype, device: torch.device) -> Tensor:
    """``(k,)``: the normalised 1-D Gaussian of ``sigma`` px, ``k = 2 ceil(3 sigma) + 1``."""
    radius = max(1, int(math.ceil(3 * sigma)))
    taps = torch.exp(-0.5 * (torch.arange(-radius, radius + 1, dtype=torch.float64) / sigma) ** 2)
    return (taps / taps.sum()).to(dtype=dtype, device=device)


@functools.lru_cache(maxsize=64)
def _gaussian_matrix(n: int, sigma: float, dtype: torch.dtype, device: torch.device) -> Tensor:
    """``(n, n)``: the 1-D Gaussian blur of ``n`` samples with zero padding as a (symmetric, banded)
    matrix, ``M[i, j] = taps[i - j]``."""
    taps = _gaussian_taps(sigma, torch.float64, torch.device("cpu"))
    radius = taps.numel() // 2
    index = torch.arange(n)
    offset = index[:, None] - index[None, :]
    matrix = torch.where(offset.abs() <= radius, taps[(offset + radius).clamp(0, 2 * radius)], torch.zeros((), dtype=torch.float64))
    return matrix.to(dtype=dtype, device=device)


def _smooth(field: Tensor, sigma: float) -> Tensor:
    """``(B, H, W)`` -> ``(B, H, W)``: a normalised Gaussian blur of ``sigma`` px, zero padding
    (separable: ``M_H @ field @ M_W``, the two 1-D blurs as matrices; two products instead of a
    dozen convolution steps on the small windows :func:`locate_target` smooths)."""
    _, h, w = field.shape
    return _gaussian_matrix(h, float(sigma), field.dtype, field.device) @ field @ _gaussian_matrix(w, float(sigma), field.dtype, field.device)


SUBPIXEL_LOCATORS = ("centroid", "none")


def locate_target(rgb, colour: str | ColourBand = "red", *, smoothing_sigma: float = 2.0,
                  subpixel: str = "centroid") -> TargetLocation:
    """Find the target of ``colour``: binary colour field, Gaussian smoothing, hard winner-take-all,
    then (``subpixel="centroid"``) the centroid of the colour's pixels within the smoothing
    kernel's reach of the winner (``ceil(3 smoothing_sigma)`` px along each axis: the pixels
    that made the winner, so another blob further away does not pull it).

    The smoothing (zero padding) and the winner-take-all run on the part of the field that can hold
    the maximum: the box around the colour's pixels widened by the kernel's radius, clipped to the
    image; outside it the smoothed field is 0, so the winner is the one of the whole field.

    Args:
        rgb: ``(B, 3, H, W)`` float in [0, 1], or ``(H, W, 3)`` / ``(B, H, W, 3)`` uint8.
        colour: a name in :data:`NAMED_COLOURS` or a :class:`ColourBand`.
        smoothing_sigma: the Gaussian smoothing before winner-take-all, pixels (about the
            target's radius in the image; 0 disables it and the winner is the blob's first pixel).
        subpixel: ``"centroid"`` or ``"none"`` (the winner's whole pixel). The whole pixel is
            up to 0.7 px off the target's centre, and the direction from the target to the arm
            3-6 px away then errs by up to about 10 degrees; the centroid of a disc's pixels is
            within 0.3 px of its centre at radii of 2 px and more (a median of 0.1 px; tested).

    Returns:
        :class:`TargetLocation` ``(coords (B, 2) px, field (B, H, W), found (B,), area (B,))``.
    """
    if not smoothing_sigma >= 0:
        raise ValueError(f"smoothing_sigma must be >= 0 pixels, got {smoothing_sigma}")
    if subpixel not in SUBPIXEL_LOCATORS:
        raise ValueError(f"subpixel must be one of {SUBPIXEL_LOCATORS}, got {subpixel!r}")
    band = colour_band(colour)
    frames = _uint8_frames(rgb)
    if frames is not None:  # 8-bit frames: the colour table
        batch, height, width = frames.shape[:3]
        inside = _table_lookup(band, frames)
        pixels, field = torch.nonzero(inside), inside.to(torch.float32)
    else:
        rgb = _checked_image(rgb)
        batch, _, height, width = rgb.shape
        pixels = _colour_pixels(rgb, band)
        field = _field_from_pixels(pixels, rgb)
    if batch == 1:
        area = torch.tensor([float(pixels.shape[0])], dtype=field.dtype, device=field.device)
    else:
        area = torch.bincount(pixels[:, 0], minlength=batch).to(field.dtype)
    found = area > 0
    if pixels.shape[0] == 0:
        return TargetLocation(torch.full((batch, 2), float("nan"), dtype=field.dtype, device=field.device), field, found, area)
    margin = max(1, int(math.ceil(3 * smoothing_sigma))) if smoothing_sigma > 0 else 0
    lo, hi = torch.aminmax(pixels[:, 1:], dim=0)
    (row_lo, column_lo), (row_hi, column_hi) = lo.tolist(), hi.tolist()
    r0, c0 = max(0, row_lo - margin), max(0, column_lo - margin)
    r1, c1 = min(height, row_hi + margin + 1), min(width, column_hi + margin + 1)
    window = field[:, r0:r1, c0:c1]
    if smoothing_sigma > 0:
        # the window's zero padding stands for the field's zeros around it (or the image's border)
        window = _smooth(window, smoothing_sigma)
    winner = winner_take_all(window, mode="hard").coords + torch.tensor([c0, r0], dtype=field.dtype, device=field.device)
    if subpixel == "centroid":
        winner = _centroid_near(pixels, winner, max(margin, 1))
    coords = winner if batch == 1 else torch.where(found[:, None], winner, torch.full_like(winner, float("nan")))
    return TargetLocation(coords, field, found, area)


def _centroid_near(pixels: Tensor, winner: Tensor, reach: int) -> Tensor:
    """The centroid (x, y) px of the ``pixels`` ``(K, 3)`` (b, row, column) of each sample within
    ``reach`` px of its ``winner`` ``(B, 2)`` along each axis; ``(B, 2)`` (the winner where none)."""
    b = pixels[:, 0]
    xy = pixels[:, [2, 1]].to(winner.dtype)
    near = ((xy - winner[b]).abs() <= reach).all(1).to(winner.dtype)
    count = torch.zeros(winner.shape[0], dtype=winner.dtype, device=winner.device).index_add_(0, b, near)
    total = torch.zeros_like(winner).index_add_(0, b, xy * near[:, None])
    return torch.where(count[:, None] > 0, total / count.clamp_min(1)[:, None], winner)


def locate_target_in_window(window: Tensor | None, origin: tuple[int, int], colour: str | ColourBand = "red",
                            locate=None) -> tuple[Tensor, bool]:
    """Find the target of ``colour`` in a window of a camera frame, in the frame's pixels.

    Args:
        window: ``(S, S, 3)`` uint8, the frame's pixels whose top-left one is ``origin``; None when
            the world rendered none (the target outside the view).
        origin: ``(x0, y0)`` px, the frame's column and row of the window's top-left pixel.
        colour: a name in :data:`NAMED_COLOURS` or a :class:`ColourBand`.
        locate: ``(rgb, colour) -> TargetLocation`` (None: :func:`locate_target` with its defaults).
    Returns:
        ``(px (2,) float32, found)``: the target's (x, y) px in the frame, NaN where not found.
    """
    if window is None:
        return torch.full((2,), float("nan")), False
    where = (locate_target if locate is None else locate)(window, colour)
    if not bool(where.found[0]):
        return torch.full((2,), float("nan")), False
    return (where.coords[0] + torch.tensor(origin, dtype=where.coords.dtype)).float(), True
