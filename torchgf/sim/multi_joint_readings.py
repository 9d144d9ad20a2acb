"""What :class:`torchgf.sim.multi_joint_world.MultiJointWorld` returns, and the checks of its
settings where they enter."""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor

from torchgf.functional._numbers import check_number
from torchgf.vision.color import colour_band

__all__ = ["TouchEvent", "check_multi_joint_settings"]


class TouchEvent(NamedTuple):
    """One touch of the target on the arm (or on the held tool), as the sensors read it.

    Attributes:
        touch: ``(T,)`` float32 taxel activations in [0, 1] (the whole tactile vector).
        target_px: ``(2,)`` float32 (x, y) px where vision (HSV band, winner-take-all) finds the
            target; NaN when it is not seen.
        seen: whether vision found the target.
        part: the part touched (``"upper_arm"``, ``"forearm"``, ``"hand"``; ``"tool"`` for the stick).
        taxel: the touched taxel's index in the tactile vector (for the tool: the grip taxel).
        target_position: ``(3,)`` m, the target's centre; contact_point: ``(3,)`` m, where it
            touches the skin (or the stick).
        true_px: ``(2,)`` px, the projection of the target's centre (ground truth).
    """

    touch: Tensor
    target_px: Tensor
    seen: bool
    part: str
    taxel: int
    target_position: Tensor
    contact_point: Tensor
    true_px: Tensor


def _number(settings: dict, name: str, low: float, high: float | None = None, *, low_open: bool = False) -> None:
    check_number(settings[name], name, low=low, high=high, low_open=low_open)


def check_multi_joint_settings(settings: dict) -> None:
    """Every setting of the world finite and in range (ValueError naming it and its value)."""
    for name in ("target_radius", "camera_distance", "full_pressure_depth", "skin_spread_taxels", "tool_radius"):
        _number(settings, name, 0.0, low_open=True)
    for name in ("skin_noise_std", "contact_tolerance", "touch_depth"):
        _number(settings, name, 0.0)
    _number(settings, "hand_roll_deg", -360.0, 360.0)
    _number(settings, "camera_fov_deg", 0.0, 179.0, low_open=True)
    _number(settings, "touch_max_angle_deg", 0.0, 90.0, low_open=True)
    if not settings["touch_depth"] < settings["target_radius"]:
        raise ValueError(f"touch_depth must be below target_radius={settings['target_radius']} m, got {settings['touch_depth']}")
    from torchgf.sim._checks import MAX_IMAGE_SIDE, check_int

    for name in ("image_width", "image_height"):
        check_int(name, settings[name], 8, MAX_IMAGE_SIDE, "the rendered image's and the model's memory stay bounded")
    look = tuple(settings["camera_look_at"])
    if len(look) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in look):
        raise ValueError(f"camera_look_at must be (horizontal, height), two finite numbers in metres, got {settings['camera_look_at']!r}")
    colour_band(settings["target_colour"])  # an unknown colour: ValueError listing the known ones
    colour_band(settings["tool_colour"])
    if colour_band(settings["tool_colour"]).name == colour_band(settings["target_colour"]).name:
        raise ValueError(f"tool_colour must differ from target_colour (vision finds the target by its colour), got {settings['tool_colour']!r}")


def vector(value, name: str, n: int, dtype=torch.float64) -> Tensor:
    """``value`` as a finite ``(n,)`` tensor; ValueError naming ``name`` otherwise."""
    v = torch.as_tensor(value, dtype=dtype).reshape(-1) if not isinstance(value, Tensor) else value.detach().to("cpu", dtype).reshape(-1)
    if v.numel() != n:
        raise ValueError(f"{name} must hold {n} numbers, got shape {tuple(torch.as_tensor(value).shape)}")
    if not bool(torch.isfinite(v).all()):
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    return v
