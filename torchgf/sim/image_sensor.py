"""An image sensor: the photons a rendered image stands for -> electrons -> digital numbers.

A renderer gives a noise-free image; a camera's sensor adds photon shot noise (Poisson on the
electrons), read noise, saturation at the full well, an analogue gain and the ADC's quantisation.
The Khepera world uses it behind its pinhole camera (:mod:`torchgf.sim.camera` re-exports it).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from torchgf._checks import check_floating, check_tensor

__all__ = ["CCD_FULL_WELL_ELECTRONS", "CCD_READ_NOISE_ELECTRONS", "ImageSensor", "sensor_response"]

#: Full-well capacity (electrons) and read noise (electrons rms) of the default image sensor: typical
#: figures of a 1/3-inch interline-transfer video CCD of the late 1990s (the Sony ICX B/W video CCDs
#: of the Khepera era, 6-7 um pixels: full well about 20 000 e-, read noise about 30 e- rms at video
#: read-out rates).
CCD_FULL_WELL_ELECTRONS = 20_000.0
CCD_READ_NOISE_ELECTRONS = 30.0


def _check_sensor_settings(full_well_electrons: float, read_noise_electrons: float, gain: float,
                           max_auto_gain: float | None, auto_gain_target: float, bits: int) -> None:
    from torchgf._checks import ArgumentTypeError, check_int, check_number

    check_number(full_well_electrons, "full_well_electrons", low=1.0, high=1e9)
    check_number(read_noise_electrons, "read_noise_electrons", low=0.0, high=1e9)
    check_number(gain, "gain", low=0.0, high=1e6, low_open=True)
    if max_auto_gain is not None:  # inf allowed: an uncapped automatic gain
        if isinstance(max_auto_gain, bool) or not isinstance(max_auto_gain, (int, float)):
            raise ArgumentTypeError(f"max_auto_gain must be None (fixed gain) or a number >= 1 (inf: uncapped), got "
                                    f"{max_auto_gain!r} ({type(max_auto_gain).__name__})")
        if not max_auto_gain >= 1.0:
            raise ValueError(f"max_auto_gain must be None (fixed gain) or >= 1 (inf: uncapped), got {max_auto_gain}")
    check_number(auto_gain_target, "auto_gain_target", low=0.0, high=1.0, low_open=True)
    check_int(bits, "bits", low=1, high=16, why="(the ADC's levels are counted in float)")


def sensor_response(irradiance: Tensor, illumination: float = 1.0, generator: torch.Generator | None = None, *,
                    full_well_electrons: float = CCD_FULL_WELL_ELECTRONS,
                    read_noise_electrons: float = CCD_READ_NOISE_ELECTRONS, gain: float = 1.0,
                    max_auto_gain: float | None = None, auto_gain_target: float = 0.4, bits: int = 8) -> Tensor:
    r"""An image sensor's digital image of a scene.

    ``irradiance`` 1 fills a pixel's well in the exposure under full light; ``illumination`` scales
    the photons (0.2: 5x fewer). Per pixel: electrons ``~ Poisson(irradiance * illumination *
    full_well)`` clipped at the full well, plus Gaussian read noise; the analogue gain (fixed
    ``gain``, or with ``max_auto_gain`` an automatic gain that brings each image's mean to
    ``auto_gain_target`` of full scale, capped at ``max_auto_gain``, ``inf`` uncapped) maps the full
    well to full scale; the ADC rounds to ``bits`` bits and clips.

    Args:
        irradiance: ``(..., H, W)`` noise-free image, fractions of the full well (>= 0).
        illumination: the light level (1: full light), >= 0.
        generator: the random stream of the sensor's noise.

    Returns:
        ``(..., H, W)`` the digital image in ``[0, 1]`` (digital number / (2^bits - 1)), the dtype of
        ``irradiance``.
    """
    check_tensor(irradiance, "irradiance", dims="(..., H, W)")
    check_floating(irradiance, "irradiance")
    if irradiance.ndim < 2:
        raise ValueError(f"irradiance must be (..., H, W), got shape {tuple(irradiance.shape)}")
    if not (math.isfinite(illumination) and illumination >= 0):
        raise ValueError(f"illumination must be finite and >= 0, got {illumination}")
    mean_electrons = (irradiance.clamp_min(0.0) * (float(illumination) * full_well_electrons)).double()
    electrons = torch.poisson(mean_electrons, generator=generator).clamp_max_(full_well_electrons)
    if read_noise_electrons > 0:
        noise = torch.randn(electrons.shape, generator=generator, dtype=electrons.dtype, device=electrons.device)
        electrons = noise.mul_(read_noise_electrons).add_(electrons)  # in place: one image is a few small calls
    signal = electrons.div_(full_well_electrons)
    if max_auto_gain is None:
        if gain != 1.0:  # (x * 1.0 is x)
            signal = signal.mul_(gain)
    else:
        mean = signal.flatten(-2).mean(-1).clamp_min(1e-12)[..., None, None]
        signal = signal * (auto_gain_target / mean).clamp(max=max_auto_gain)
    levels = float(2 ** int(bits) - 1)
    return signal.mul_(levels).round_().clamp_(0.0, levels).div_(levels).to(irradiance.dtype)


class ImageSensor(nn.Module):
    r"""A camera's image sensor (:func:`sensor_response`): shot noise, read noise, full well, analogue
    gain (fixed by default, optionally automatic with a cap), ADC quantisation.

    Defaults: the 1/3-inch video CCD of the era (:data:`CCD_FULL_WELL_ELECTRONS` 20 000 e-,
    :data:`CCD_READ_NOISE_ELECTRONS` 30 e-), a fixed gain of 1 (the full well is full scale) and an
    8-bit ADC. A fixed gain is the default because a camera that keeps its gain fails in the dark for
    the physical reason a real one does (its image is darker); ``max_auto_gain=inf`` is an uncapped
    automatic gain that hides the illumination from everything downstream.

    Args:
        full_well_electrons: electrons at full scale (per pixel and exposure).
        read_noise_electrons: read noise, electrons rms.
        gain: the fixed analogue gain (1: the full well reads full scale).
        max_auto_gain: None for the fixed gain, else the cap of the automatic gain (``inf``: none).
        auto_gain_target: the automatic gain's target mean, a fraction of full scale.
        bits: the ADC's resolution.

    Shape:
        ``forward``: irradiance ``(..., H, W)`` -> digital image ``(..., H, W)`` in ``[0, 1]``.
    """

    def __init__(self, full_well_electrons: float = CCD_FULL_WELL_ELECTRONS,
                 read_noise_electrons: float = CCD_READ_NOISE_ELECTRONS, gain: float = 1.0,
                 max_auto_gain: float | None = None, auto_gain_target: float = 0.4, bits: int = 8) -> None:
        super().__init__()
        _check_sensor_settings(full_well_electrons, read_noise_electrons, gain, max_auto_gain, auto_gain_target, bits)
        self.full_well_electrons = float(full_well_electrons)
        self.read_noise_electrons = float(read_noise_electrons)
        self.gain = float(gain)
        self.max_auto_gain = None if max_auto_gain is None else float(max_auto_gain)
        self.auto_gain_target = float(auto_gain_target)
        self.bits = int(bits)

    def forward(self, irradiance: Tensor, illumination: float = 1.0, generator: torch.Generator | None = None) -> Tensor:
        return sensor_response(irradiance, illumination, generator, full_well_electrons=self.full_well_electrons,
                               read_noise_electrons=self.read_noise_electrons, gain=self.gain,
                               max_auto_gain=self.max_auto_gain, auto_gain_target=self.auto_gain_target, bits=self.bits)

    def pixel_snr(self, irradiance: Tensor, illumination: float = 1.0, generator: torch.Generator | None = None) -> float:
        """The measured pixel SNR of one scene: two exposures of ``irradiance`` ``(H, W)``; the signal
        is their mean pixel value, the noise the rms of their difference over sqrt(2)."""
        a, b = self(torch.stack([irradiance, irradiance]), illumination, generator).double().unbind(0)
        noise = float((a - b).square().mean().sqrt()) / math.sqrt(2.0)
        return float((a + b).mean() / 2) / max(noise, 1e-12)

    def extra_repr(self) -> str:
        return (f"full_well_electrons={self.full_well_electrons}, read_noise_electrons={self.read_noise_electrons}, "
                f"gain={self.gain}, max_auto_gain={self.max_auto_gain}, auto_gain_target={self.auto_gain_target}, "
                f"bits={self.bits}")
