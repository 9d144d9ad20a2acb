"""The body schema and peripersonal space of Pugach et al. 2019 (2.2.3-2.2.4), composed of
torchgf.nn modules.

Three parts, named as in the paper (Fig. 4, 5):

- **HE, the arm in the eye-centred frame** (2.2.4.1): a :class:`~torchgf.nn.GainField` binds the
  motor angle's population code (100 units) with the tactile vector (T taxels) into a visual
  field of H x W perceptron units. It learns by SGD on touch events, touch being the go-signal
  (no touch, no learning). Activating every taxel at one angle reads out the whole arm (the body
  schema, Fig. 6), which two mean-field filters with thresholds denoise (Fig. 7). A Gaussian 2-D
  mask on the output gives the arm a smooth receptive field: the peripersonal space.
- **TE, the target in the eye-centred frame** (2.2.4.2): a Gaussian field centred on the target
  that vision found (HSV band, winner-take-all; :mod:`torchgf.vision.color`).
- **TH, the target in the arm-centred frame** (2.2.4.3): the product of the arm's field and the
  target's field. Its winner is the mutual centre point; its amplitude there is the proximity in
  [0, 1] (1 when the skin confirms a touch; 0 outside the peripersonal space); the vector from
  the target to the mutual centre is the orientation (it points from the target to the arm).

Shapes: angles ``(B,)`` degrees; touch ``(B, T)``; fields ``(B, H, W)``; pixel coordinates
``(B, 2)`` as (x, y) = (column, row).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from torchgf._checks import MAX_CODE_UNITS, MAX_IMAGE_SIDE, check_finite, check_int, check_number, check_size, check_tensor
from torchgf.models.peripersonal_readout import PeripersonalReadout, PeripersonalReading, ReadoutSettings
from torchgf.nn import GainField, GaussianField2d, GoSignalSGD, PopulationCode

__all__ = ["BodySchema", "PeripersonalReading"]


def _deprecated(old: str, new: str) -> None:
    import warnings

    warnings.warn(f"{old} is deprecated and will be removed in the next release; use {new}", DeprecationWarning,
                  stacklevel=3)


class BodySchema(nn.Module):
    """HE, TE and TH of Pugach et al. 2019.

    Args:
        n_taxels: T, the skin's taxels (the tactile vector's size).
        height, width: the visual field, H x W (the paper: 120 x 160, the camera's pixels).
        n_motor_units: the motor angle's population code (the paper: 100 units).
        motor_low_deg, motor_high_deg: the coded range of the motor angle (the paper: 0..100°).
        motor_sigma_units: the motor code's tuning width, in unit spacings (2: neighbouring
            angles share units, so that HE generalises between the random angles it is taught at).
        motor_truncate: the motor code is exactly zero beyond this many sigmas (sparse inputs).
        mode, rank: the GainField's mode (``full``, ``sparse``, ``factored``) and rank (factored only).
        lr: the go-signal SGD learning rate. This and the other defaults are the values
            Experiment 1 runs (its results page gives what they reach).
        teaching_sigma_px: the width of the Gaussian field of the touched target that HE learns
            to predict (the desired output D), px: narrow, so that the learned arm is sharp.
        touch_threshold: a taxel activation above this is a touch (the go-signal and the
            proximity's confirmation); activations at or below it are read as 0 (which keeps the
            tactile vector sparse). Set it from the skin's noise:
            :meth:`torchgf.sim.jaco.skin.Skin.touch_threshold`; 0.05 is the noise-free skin's.
        readout: the :class:`~torchgf.models.peripersonal_readout.ReadoutSettings` of TE, TH, the
            mask and the denoising.

    Attributes:
        motor: the :class:`PopulationCode` of the angle.
        arm_in_eye: HE, ``GainField(n_motor_units, n_taxels, height * width)``, no bias, weights
            starting at zero (a visual unit is silent until touches teach it; in the factored
            mode the output factors start at zero, the input factors at random).
    """

    def __init__(self, n_taxels: int, height: int = 120, width: int = 160, *, n_motor_units: int = 100,
                 motor_low_deg: float = 0.0, motor_high_deg: float = 100.0, motor_sigma_units: float = 2.0,
                 motor_truncate: float = 3.0, mode: str = "sparse", rank: int = 64, lr: float = 0.1,
                 teaching_sigma_px: float = 2.0, touch_threshold: float = 0.05,
                 readout: ReadoutSettings = ReadoutSettings(), device=None, dtype=None) -> None:
        super().__init__()
        check_size(n_taxels, "n_taxels", MAX_CODE_UNITS)  # a skin's taxels: the tactile vector's size
        check_size(height, "height", MAX_IMAGE_SIDE, unit="px")
        check_size(width, "width", MAX_IMAGE_SIDE, unit="px")
        check_number(touch_threshold, "touch_threshold", low=0.0, high=1.0, high_open=True)
        if check_int(n_motor_units, "n_motor_units") < 3:
            raise ValueError(f"n_motor_units must be an int >= 3 (the motor code's peak decoding reads three "
                             f"units), got {n_motor_units!r}")
        for name, value in (("motor_low_deg", motor_low_deg), ("motor_high_deg", motor_high_deg),
                            ("motor_sigma_units", motor_sigma_units), ("lr", lr)):
            check_number(value, name)
        if mode == "factored":
            check_size(rank, "rank", MAX_CODE_UNITS)
        self.n_taxels, self.height, self.width = int(n_taxels), int(height), int(width)
        spacing = (motor_high_deg - motor_low_deg) / (n_motor_units - 1)
        self.motor = PopulationCode(n_motor_units, low=motor_low_deg, high=motor_high_deg,
                                    sigma=motor_sigma_units * spacing, out_of_range="error",
                                    truncate=motor_truncate, device=device, dtype=dtype)
        self.arm_in_eye = GainField(n_motor_units, n_taxels, height * width, bias=False, mode=mode,
                                    rank=rank if mode == "factored" else None, device=device, dtype=dtype)
        # a visual unit is silent until touches teach it: W = 0 (factored: the output factors)
        nn.init.zeros_(self.arm_in_eye.factor_out if mode == "factored" else self.arm_in_eye.weight)
        self.rule = GoSignalSGD(lr=lr)
        self.teaching_field_of = GaussianField2d(height, width, teaching_sigma_px)
        self.readout = PeripersonalReadout(height, width, readout)
        self.touch_threshold = float(touch_threshold)

    @property
    def orientation_floor(self) -> float:
        """Below this proximity TH reports no orientation (the readout's)."""
        return self.readout.orientation_floor

    # -- HE -------------------------------------------------------------------------------------
    def _on_device(self, t: Tensor, name: str) -> None:
        if t.device != self.motor.centers.device:
            raise ValueError(f"{name} is on {t.device} but the model is on {self.motor.centers.device}; move one of them")

    def _angles(self, angle_deg: Tensor | float) -> Tensor:
        if isinstance(angle_deg, Tensor):
            self._on_device(angle_deg, "angle_deg")
            if angle_deg.ndim > 1:
                raise ValueError(f"angle_deg must be a number or have shape (B,), got shape {tuple(angle_deg.shape)}")
            if angle_deg.dtype == torch.bool or angle_deg.is_complex():
                raise TypeError(f"angle_deg must be real degrees, got dtype {angle_deg.dtype}")
        elif not isinstance(angle_deg, (int, float, list, tuple)):
            raise TypeError(f"angle_deg must be a number, a sequence or a tensor of degrees, got {type(angle_deg).__name__}")
        angle = torch.as_tensor(angle_deg, dtype=self.motor.centers.dtype, device=self.motor.centers.device)
        return angle.reshape(-1)

    def _touch(self, touch: Tensor) -> Tensor:
        check_tensor(touch, "touch", ndim=2, dims=f"(B, T={self.n_taxels})")
        self._on_device(touch, "touch")
        if touch.shape[1] != self.n_taxels:
            raise ValueError(f"touch must have shape (B, T={self.n_taxels}), got shape {tuple(touch.shape)}")
        touch = touch.to(self.motor.centers.dtype)
        # a taxel below the detection threshold is silent: the tactile vector stays sparse
        return torch.where(touch > self.touch_threshold, touch, torch.zeros_like(touch))

    def arm_field(self, angle_deg: Tensor | float, touch: Tensor) -> Tensor:
        """HE's visual prediction ``(B, H, W)`` for the motor angle and the tactile vector."""
        x = self.motor(self._angles(angle_deg))
        return self.arm_in_eye(x, self._touch(touch)).view(-1, self.height, self.width)

    def teaching_field(self, target_px: Tensor) -> Tensor:
        """The desired output D ``(B, H, W)`` for a touched target seen at ``target_px`` ``(B, 2)``."""
        return self.teaching_field_of(target_px.to(self.motor.centers.dtype))

    def learn_(self, angle_deg: Tensor, touch: Tensor, target_field: Tensor, go: Tensor | None = None) -> Tensor:
        """One go-signal SGD step of HE toward ``target_field`` ``(B, H, W)`` (e.g.
        :meth:`teaching_field` of where vision found the touching target), in place.

        ``go`` defaults to the touch itself: 1 where any taxel exceeds ``touch_threshold``, else 0
        (no touch, no learning). Returns the go-weighted error. A step that would leave a
        non-finite weight is refused before any weight moves (:class:`~torchgf.nn.GoSignalSGD`).
        """
        check_finite(touch, "touch")  # sensor data about to write weights: checked once, here
        touch = self._touch(touch)
        check_tensor(target_field, "target_field", ndim=3, dims=f"(B, H={self.height}, W={self.width})")
        if go is None:
            go = (touch.amax(1) > self.touch_threshold).to(touch.dtype)
        x = self.motor(self._angles(angle_deg))
        d = target_field.reshape(target_field.shape[0], -1).to(touch.dtype)
        return self.rule.step(self.arm_in_eye, x, touch, d, go)

    def learn(self, angle_deg: Tensor, touch: Tensor, target_field: Tensor, go: Tensor | None = None) -> Tensor:
        """Deprecated alias of :meth:`learn_`."""
        _deprecated("BodySchema.learn", "BodySchema.learn_")
        return self.learn_(angle_deg, touch, target_field, go)

    def body_schema(self, angle_deg: Tensor | float) -> Tensor:
        """The whole arm in the visual field (Fig. 6): HE with every taxel active, ``(B, H, W)``."""
        angle = self._angles(angle_deg)
        return self.arm_field(angle, torch.ones(angle.shape[0], self.n_taxels, dtype=angle.dtype, device=angle.device))

    def body_schema_at(self, angle_deg: Tensor | float, pixels: Tensor) -> Tensor:
        """:meth:`body_schema` at a few pixels only: ``pixels`` ``(B, P)`` flat indices
        (``row * W + column``), one row per angle; returns ``(B, P)``. It reads only the weights of
        the active motor units at those pixels, not the whole field."""
        angle = self._angles(angle_deg)
        check_tensor(pixels, "pixels", ndim=2, dims=f"(B={angle.shape[0]}, P)")
        self._on_device(pixels, "pixels")
        if pixels.shape[0] != angle.shape[0] or pixels.dtype != torch.long:
            raise ValueError(f"pixels must be long indices of shape (B={angle.shape[0]}, P), got dtype {pixels.dtype} "
                             f"and shape {tuple(pixels.shape)}")
        if pixels.numel() and (int(pixels.min()) < 0 or int(pixels.max()) >= self.height * self.width):
            raise ValueError(f"pixels must index the {self.height} x {self.width} field, got indices from "
                             f"{int(pixels.min())} to {int(pixels.max())}")
        x = self.motor(angle)
        layer = self.arm_in_eye
        if layer.mode not in ("full", "sparse"):
            return self.body_schema(angle).flatten(1).gather(1, pixels)
        active = int((x != 0).sum(1).max()) if x.numel() else 0
        values, units = x.topk(max(active, 1), dim=1)  # (B, K): the motor code is truncated, most units are 0
        # weight_ijk (in1, in2, out) at (unit, every taxel, pixel): (B, K, P, in2), summed over the taxels
        w = layer.weight_ijk[units[:, :, None], :, pixels[:, None, :]].sum(-1)
        return torch.einsum("bk,bkp->bp", values, w)

    def denoise(self, field: Tensor) -> Tensor:
        """Fig. 7: the larger mean filter and threshold, then the smaller; a binary ``(B, H, W)``
        (:meth:`PeripersonalReadout.denoise`)."""
        return self.readout.denoise(field)

    def peripersonal_field(self, angle_deg: Tensor | float) -> Tensor:
        """The arm's receptive field: the Gaussian 2-D mask over the denoised body schema,
        peak 1 on the arm, falling off around it ``(B, H, W)``."""
        return self.readout.peripersonal(self.denoise(self.body_schema(angle_deg)))

    # -- TE -------------------------------------------------------------------------------------
    def target_field(self, target_px: Tensor) -> Tensor:
        """TE: the Gaussian field ``(B, H, W)`` of the target found at ``target_px`` ``(B, 2)``."""
        return self.readout.target_field(target_px.to(self.motor.centers.dtype))

    # -- TH -------------------------------------------------------------------------------------
    def relate(self, arm_field: Tensor, target_px: Tensor, touch: Tensor | None = None,
               seen: Tensor | None = None) -> PeripersonalReading:
        """TH: the target relative to the arm, from the arm's receptive field ``(B, H, W)``
        (e.g. :meth:`peripersonal_field`) and the target's position ``(B, 2)`` px; ``seen``
        ``(B,)`` bool (default all) marks where vision found it: elsewhere ``target_px`` is
        ignored (it may be NaN), TE is empty, and only a touch gives a proximity."""
        check_tensor(arm_field, "arm_field", ndim=3, dims=f"(B, H={self.height}, W={self.width})")
        check_tensor(target_px, "target_px", ndim=2, last=2, dims=f"(B={arm_field.shape[0]}, 2)")
        self._on_device(arm_field, "arm_field")
        self._on_device(target_px, "target_px")
        touched = None if touch is None else self._touch(touch).amax(1) > self.touch_threshold
        return self.readout.relate(arm_field, target_px, touched, seen)

    def forward(self, angle_deg: Tensor | float, target_px: Tensor, touch: Tensor | None = None) -> PeripersonalReading:
        """HE (whole arm, masked) x TE -> TH, for an angle and a target seen at ``target_px``."""
        return self.relate(self.peripersonal_field(angle_deg), target_px, touch)

    def extra_repr(self) -> str:
        return f"n_taxels={self.n_taxels}, field={self.height}x{self.width}, mode={self.arm_in_eye.mode!r}"
