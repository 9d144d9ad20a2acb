"""The JACO worlds' settings checked where they enter (finite, in range; ValueError naming the
setting and its value), and the refusal of a GUI without a display."""

from __future__ import annotations

import math
import os
import sys
from types import SimpleNamespace

import torch
from torch import Tensor

from torchgf._checks import check_number
from torchgf.vision.color import colour_band

__all__ = ["MAX_RATE_HZ", "check_display", "check_multi_joint_settings", "check_world_settings", "vector", "vector3"]

MAX_RATE_HZ = 1e4  # a sensor rate above this has no meaning here (camera 30 Hz, skin 40 Hz)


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
    number("vertical_fov_deg", 0.0, 179.0, low_open=True)
    from torchgf._checks import MAX_CAMERA_SIDE, MAX_TAXELS, check_int

    check_int(s.seed, "seed", low=0)
    number("initial_angle_deg", -360.0, 360.0)
    for name in ("image_width", "image_height"):
        check_int(getattr(s, name), name, low=1, high=MAX_CAMERA_SIDE, why="(the rendered image's and the model's memory stay bounded)")
    for name in ("taxel_rows", "taxel_columns"):
        check_int(getattr(s, name), name, low=1, high=MAX_TAXELS)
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


def _number(settings: dict, name: str, low: float, high: float | None = None, *, low_open: bool = False) -> None:
    check_number(settings[name], name, low=low, high=high, low_open=low_open)


def check_multi_joint_settings(settings: dict) -> None:
    """Every setting of the world finite and in range (ValueError naming it and its value)."""
    for name in ("target_radius", "camera_distance", "full_pressure_depth", "skin_spread_taxels", "tool_radius"):
        _number(settings, name, 0.0, low_open=True)
    for name in ("skin_noise_std", "contact_tolerance", "touch_depth"):
        _number(settings, name, 0.0)
    _number(settings, "hand_roll_deg", -360.0, 360.0)
    _number(settings, "vertical_fov_deg", 0.0, 179.0, low_open=True)
    _number(settings, "touch_max_angle_deg", 0.0, 90.0, low_open=True)
    if not settings["touch_depth"] < settings["target_radius"]:
        raise ValueError(f"touch_depth must be below target_radius={settings['target_radius']} m, got {settings['touch_depth']}")
    from torchgf._checks import MAX_CAMERA_SIDE, check_int

    for name in ("image_width", "image_height"):
        check_int(settings[name], name, low=8, high=MAX_CAMERA_SIDE, why="(the rendered image's and the model's memory stay bounded)")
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
