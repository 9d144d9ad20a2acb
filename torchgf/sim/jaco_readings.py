"""What :class:`torchgf.sim.jaco_world.JacoSkinWorld` returns (sensor readings, ground truth), and
the checks of its settings where they enter."""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from types import SimpleNamespace
from typing import NamedTuple

import torch
from torch import Tensor

from torchgf.functional._numbers import check_number
from torchgf.robots.sleeve import Sleeve
from torchgf.vision.color import colour_band

__all__ = ["Observation", "SkinDistance", "Touch", "check_display", "check_world_settings", "make_skin"]

MAX_RATE_HZ = 1e4  # a sensor rate above this has no meaning here (camera 30 Hz, skin 40 Hz)


@dataclass(frozen=True)
class Observation:
    """One reading of the world's sensors.

    Attributes:
        rgb: ``(H, W, 3)`` uint8 camera frame (a view of the renderer's RGBA buffer);
            :func:`torchgf.vision.color.locate_target` takes it as it is (fastest), and
            :func:`torchgf.vision.color.image_to_tensor` makes it ``(1, 3, H, W)`` float.
        skin: ``(T,)`` float32 taxel activations in [0, 1].
        joint_angle_deg: proprioception of the protocol angle, degrees (with the joint noise).
        joint_positions: ``(6,)`` float64 proprioception of every joint, radians (with the noise).
        time: simulated time of the reading, s.
        frame_time, skin_time: when the frame and the skin reading were taken, s (they are held
            between their sensor's ticks in :meth:`JacoSkinWorld.step`).
        new_frame, new_skin: whether this reading brought a new frame / skin sample.
    """

    rgb: Tensor
    skin: Tensor
    joint_angle_deg: float
    joint_positions: Tensor
    time: float
    frame_time: float
    skin_time: float
    new_frame: bool = True
    new_skin: bool = True


class Touch(NamedTuple):
    """Where :meth:`JacoSkinWorld.touch_taxel` put the target: ``taxel`` index; ``target_position``
    ``(3,)`` m; ``contact_point`` ``(3,)`` m (the taxel's centre on the skin); ``contact_pixel`` and
    ``target_pixel`` ``(2,)`` px (x, y)."""

    taxel: int
    target_position: Tensor
    contact_point: Tensor
    contact_pixel: Tensor
    target_pixel: Tensor


class SkinDistance(NamedTuple):
    """The nearest point of the skin sleeve's surface to each query point (``...`` = the queries'
    batch shape): ``distance`` ``(...,)`` m (negative inside the sleeve), ``point`` ``(..., 3)`` m,
    ``normal`` ``(..., 3)`` the outward normal there, ``pixel`` ``(..., 2)`` where the camera sees
    that point (x, y) px, ``s`` ``(...,)`` m along the sleeve and ``phi`` ``(...,)`` rad around it
    (skin-frame coordinates, see :mod:`torchgf.robots.jaco`)."""

    distance: Tensor
    point: Tensor
    normal: Tensor
    pixel: Tensor
    s: Tensor
    phi: Tensor


def vector3(value, name: str) -> Tensor:
    """``value`` as a finite float64 ``(3,)`` vector, m; ValueError naming ``name`` otherwise."""
    v = torch.as_tensor(value, dtype=torch.float64).reshape(-1)
    if v.numel() != 3:
        raise ValueError(f"{name} must be 3 numbers (x, y, z) in metres, got {value!r}")
    if not bool(torch.isfinite(v).all()):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def check_world_settings(s: SimpleNamespace) -> None:
    """Every world setting finite and in range, checked where it enters (a rate of inf or 1e12
    would make :meth:`JacoSkinWorld.step` meaningless; a NaN noise would poison every reading)."""
    def number(name, low, high=None, *, low_open=False):
        check_number(getattr(s, name), name, low=low, high=high, low_open=low_open)

    for name in ("camera_rate_hz", "skin_rate_hz"):
        number(name, 0.0, MAX_RATE_HZ, low_open=True)
    for name in ("target_radius", "camera_distance", "full_pressure_depth", "skin_spread_taxels"):
        number(name, 0.0, low_open=True)
    for name in ("skin_noise_std", "joint_noise_deg", "contact_tolerance"):
        number(name, 0.0)
    number("camera_fov_deg", 0.0, 179.0, low_open=True)
    from torchgf.sim._checks import MAX_IMAGE_SIDE, MAX_TAXELS, check_int

    check_int("seed", s.seed, 0)
    number("initial_angle_deg", -360.0, 360.0)
    for name in ("image_width", "image_height"):
        check_int(name, getattr(s, name), 1, MAX_IMAGE_SIDE, "the rendered image's and the model's memory stay bounded")
    for name in ("taxel_rows", "taxel_columns"):
        check_int(name, getattr(s, name), 1, MAX_TAXELS)
    if s.taxel_rows * s.taxel_columns > MAX_TAXELS:
        raise ValueError(f"taxel_rows x taxel_columns must be <= {MAX_TAXELS} taxels (the skin's and the body schema's "
                         f"memory grow with them), got {s.taxel_rows} x {s.taxel_columns}")
    look = tuple(s.camera_look_at)
    if len(look) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in look):
        raise ValueError(f"camera_look_at must be (horizontal, height), two finite numbers in metres, got {s.camera_look_at!r}")
    if s.skin not in ("taxels", "eit"):
        raise ValueError(f"skin must be 'taxels' or 'eit', got {s.skin!r}")
    colour_band(s.target_colour)  # an unknown colour: ValueError listing the known ones


def check_display(gui: bool) -> None:
    """PyBullet's GUI without a display blocks forever (measured): refuse it at once instead."""
    if gui and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError("gui=True needs a display, and none is set (DISPLAY is empty); use gui=False (headless)")


def make_skin(s: SimpleNamespace, radius: float, length: float):
    """The world's skin for its settings ``s`` on a sleeve of ``radius`` and ``length`` m: the taxel
    skin, or the EIT sheet (its own noise model and threshold: ``skin_noise_std`` and
    ``skin_spread_taxels`` are the taxel skin's)."""
    sleeve = Sleeve(s.taxel_rows, s.taxel_columns, radius, length)
    common = dict(tolerance=s.contact_tolerance, full_depth=s.full_pressure_depth, rate_hz=s.skin_rate_hz, seed=s.seed)
    if s.skin == "eit":
        from torchgf.sim.eit_skin import EITSkin

        return EITSkin(sleeve, **common)
    from torchgf.sim.skin import Skin

    return Skin(sleeve, spread_taxels=s.skin_spread_taxels, noise_std=s.skin_noise_std, **common)
