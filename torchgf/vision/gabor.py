"""A bank of complex Gabor filters applied at the points of a retinotopic grid, as torch
convolutions (kornia has no Gabor filter).

The view cells of Strösslin et al. 2002 (after Arleo et al. 2001) store "the magnitudes of the
complex filter responses" of a grey-scale image: for every filter ``f`` (a wavelength and an
orientation) and every grid point ``p``, ``|sum_x K_f(x - p) I(x)|``, with the complex kernel

    K(x, y) = exp(-(x'^2 + gamma^2 y'^2) / (2 sigma^2)) * exp(i 2 pi x' / lambda),
    x' = x cos(theta) + y sin(theta),  y' = -x sin(theta) + y cos(theta).

The real part is made zero-mean (a uniform image gives no response) and each kernel's envelope
sums to 1, so the magnitudes are in the image's brightness units (a local contrast).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from torchgf._checks import MAX_IMAGE_SIDE, check_floating, check_number, check_size, check_tensor

#: The longest kernel side (px): a 1025 x 1025 kernel pair is 8 MiB per filter in float32, and the
#: convolution costs k^2 per grid point (the default bank's kernels are 25 px).
MAX_KERNEL_SIDE = 1025
#: The most orientations per wavelength (one per degree of the half circle they cover).
MAX_ORIENTATIONS = 180

__all__ = ["GaborFilterBank", "gabor_kernels", "gabor_magnitudes"]


def gabor_kernels(wavelengths: tuple[float, ...] | list[float], n_orientations: int, *, sigma_factor: float = 0.5,
                  gamma: float = 1.0, size: int | None = None, device=None, dtype=None) -> Tensor:
    """The complex Gabor kernels, as ``(F, 2, k, k)`` real and imaginary parts.

    Args:
        wavelengths: the carrier wavelengths ``lambda`` (px), each > 2.
        n_orientations: orientations ``theta = pi * o / n_orientations``, ``o = 0 .. n-1``.
        sigma_factor: the envelope width as a fraction of the wavelength, ``sigma = sigma_factor * lambda``.
        gamma: the envelope's aspect ratio (1 = round).
        size: the kernel side k (odd); default ``2 * ceil(3 sigma_max) + 1``.
    Returns:
        ``(F, 2, k, k)`` with ``F = len(wavelengths) * n_orientations``, wavelength-major.
    """
    if isinstance(wavelengths, (str, bytes)) or not hasattr(wavelengths, "__iter__"):
        raise TypeError(f"wavelengths must be a sequence of numbers (px), got {wavelengths!r} "
                        f"(a {type(wavelengths).__name__})")
    wavelengths = [check_number(w, f"wavelengths[{i}]") for i, w in enumerate(wavelengths)]
    if not wavelengths or any(not w > 2 for w in wavelengths):
        raise ValueError(f"wavelengths must be a non-empty list of values > 2 px, got {wavelengths}")
    check_size(n_orientations, "n_orientations", MAX_ORIENTATIONS)
    check_number(sigma_factor, "sigma_factor", low=0.0, low_open=True)
    check_number(gamma, "gamma", low=0.0, low_open=True)
    sigma_max = sigma_factor * max(wavelengths)
    if size is None:
        size = 2 * math.ceil(3 * sigma_max) + 1
        if size > MAX_KERNEL_SIDE:
            raise ValueError(f"the kernel side 2 ceil(3 sigma_factor max(wavelengths)) + 1 = {size} px is over the limit "
                             f"of {MAX_KERNEL_SIDE} px (the limit keeps memory bounded): shorter wavelengths or a "
                             f"smaller sigma_factor")
    check_size(size, "size", MAX_KERNEL_SIDE, unit="px")
    if size < 3 or size % 2 == 0:
        raise ValueError(f"size must be an odd number >= 3, got {size}")
    dtype = dtype or torch.get_default_dtype()
    half = size // 2
    coords = torch.arange(-half, half + 1, device=device, dtype=torch.float64)
    y, x = torch.meshgrid(coords, coords, indexing="ij")
    out = []
    for lam in wavelengths:
        sigma = sigma_factor * lam
        for o in range(n_orientations):
            theta = math.pi * o / n_orientations
            xr = x * math.cos(theta) + y * math.sin(theta)
            yr = -x * math.sin(theta) + y * math.cos(theta)
            envelope = torch.exp(-(xr**2 + gamma**2 * yr**2) / (2 * sigma**2))
            envelope = envelope / envelope.sum()
            phase = 2 * math.pi * xr / lam
            real = envelope * torch.cos(phase)
            real = real - envelope * (real.sum() / envelope.sum())  # zero-mean real part
            imag = envelope * torch.sin(phase)
            out.append(torch.stack([real, imag]))
    return torch.stack(out).to(dtype)


def gabor_magnitudes(images: Tensor, kernels: Tensor, stride: int, pool: int = 1) -> Tensor:
    """The magnitudes of the complex responses at a grid of points ``stride`` px apart.

    The image is padded by reflection, so the grid point ``(i, j)`` sits on pixel
    ``(i * stride, j * stride)``. With ``pool > 1`` the magnitudes are then averaged over blocks of
    ``pool x pool`` grid points (complex-cell pooling: tolerance to small shifts of the view).

    Args:
        images: ``(B, 1, H, W)`` or ``(B, H, W)`` grey-scale images (brightness in ``[0, 1]``).
        kernels: ``(F, 2, k, k)`` from :func:`gabor_kernels`.
        stride: the grid spacing (px, >= 1).
        pool: the pooling block (grid points, >= 1).
    Returns:
        ``(B, F, h, w)`` non-negative, ``h = ceil(ceil(H / stride) / pool)`` (likewise ``w``).
    """
    check_tensor(images, "images", ndim=(3, 4), dims="(B, 1, H, W) or (B, H, W)")
    check_floating(images, "images")  # values are not checked here (no host sync): NaN in, NaN out
    check_tensor(kernels, "kernels", ndim=4, dims="(F, 2, k, k)")
    if kernels.shape[1] != 2 or kernels.shape[2] != kernels.shape[3]:
        raise ValueError(f"kernels must have shape (F, 2, k, k), got {tuple(kernels.shape)}")
    check_size(stride, "stride", MAX_IMAGE_SIDE, unit="px")
    check_size(pool, "pool", MAX_IMAGE_SIDE, unit="grid points")
    if images.ndim == 3:
        images = images[:, None]
    if images.shape[1] != 1:
        raise ValueError(f"images must have one (grey) channel, got shape {tuple(images.shape)}")
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    if pool < 1:
        raise ValueError(f"pool must be >= 1, got {pool}")
    if min(images.shape[-2:]) < 1:
        raise ValueError(f"images must have at least one pixel, got shape {tuple(images.shape)}")
    if images.device != kernels.device:
        raise ValueError(f"images is on {images.device} but the kernels are on {kernels.device}; move one of them")
    if images.shape[0] == 0:  # an empty batch: the output's shape without the convolution
        h, w = -(-images.shape[-2] // stride), -(-images.shape[-1] // stride)
        return images.new_zeros(0, kernels.shape[0], -(-h // pool), -(-w // pool), dtype=kernels.dtype)
    k = kernels.shape[-1]
    pad = k // 2
    h, w = images.shape[-2:]
    mode = "reflect" if pad < min(h, w) else "replicate"
    padded = F.pad(images.to(kernels.dtype), (pad, pad, pad, pad), mode=mode)
    weight = kernels.reshape(-1, 1, k, k)
    resp = F.conv2d(padded, weight, stride=stride)  # (B, 2F, h', w')
    resp = resp.view(resp.shape[0], -1, 2, *resp.shape[-2:])
    magnitude = resp.square().sum(2).sqrt()
    if pool > 1:
        magnitude = F.avg_pool2d(magnitude, pool, ceil_mode=True)
    return magnitude


class GaborFilterBank(nn.Module):
    r"""Gabor magnitudes of grey images at a retinotopic grid: the view cells' visual features.

    Args:
        wavelengths: carrier wavelengths (px).
        n_orientations: orientations per wavelength.
        stride: the grid spacing (px).
        pool: magnitudes averaged over ``pool x pool`` grid points.
        sigma_factor, gamma, size: see :func:`gabor_kernels`.

    Shape:
        - forward: ``(B, 1, H, W)`` or ``(B, H, W)`` -> ``(B, F, h, w)``,
          ``h = ceil(ceil(H / stride) / pool)``.
        - features: the same, flattened to ``(B, F * h * w)``.

    Attributes:
        kernels: buffer ``(F, 2, k, k)``.

    Examples:
        >>> bank = GaborFilterBank((8.0, 16.0), 4, stride=4, pool=4)
        >>> bank.features(torch.rand(1, 48, 64)).shape
        torch.Size([1, 96])
    """

    def __init__(self, wavelengths: tuple[float, ...] = (8.0, 16.0), n_orientations: int = 4, stride: int = 4,
                 pool: int = 4, *, sigma_factor: float = 0.5, gamma: float = 1.0, size: int | None = None, device=None,
                 dtype=None) -> None:
        super().__init__()
        self.stride = check_size(stride, "stride", MAX_IMAGE_SIDE, unit="px")
        self.pool = check_size(pool, "pool", MAX_IMAGE_SIDE, unit="grid points")
        self.n_orientations = check_size(n_orientations, "n_orientations", MAX_ORIENTATIONS)
        self.register_buffer("kernels", gabor_kernels(wavelengths, self.n_orientations,
                                                      sigma_factor=sigma_factor, gamma=gamma, size=size,
                                                      device=device, dtype=dtype))
        self.wavelengths = tuple(float(w) for w in wavelengths)
        self.sigma_factor = float(sigma_factor)
        self.gamma = float(gamma)

    @property
    def n_filters(self) -> int:
        return self.kernels.shape[0]

    def n_features(self, height: int, width: int) -> int:
        """The feature length for ``height x width`` images."""
        h = math.ceil(math.ceil(height / self.stride) / self.pool)
        w = math.ceil(math.ceil(width / self.stride) / self.pool)
        return self.n_filters * h * w

    def forward(self, images: Tensor) -> Tensor:
        return gabor_magnitudes(images, self.kernels, self.stride, self.pool)

    def features(self, images: Tensor) -> Tensor:
        return self(images).flatten(1)

    def extra_repr(self) -> str:
        return (f"wavelengths={self.wavelengths}, n_orientations={self.n_orientations}, stride={self.stride}, "
                f"pool={self.pool}, "
                f"sigma_factor={self.sigma_factor}, gamma={self.gamma}, size={self.kernels.shape[-1]}")
