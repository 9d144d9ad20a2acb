"""The JACO worlds' calls to PyBullet's TinyRenderer: one fixed lighting, the camera's RGB frame
(of the whole view or of a window of it) and the segmentation mask."""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["LIGHT", "render_rgb", "render_segmentation", "window_projection"]

LIGHT = {  # fixed, explicit lighting (the renderer's options are sticky: always pass them all)
    "lightDirection": (-0.4, -1.0, 1.2),
    "lightColor": (1.0, 1.0, 1.0),
    "lightDistance": 3.0,
    "lightAmbientCoeff": 0.6,
    "lightDiffuseCoeff": 0.45,
    "lightSpecularCoeff": 0.0,
    "shadow": 0,
}


def render_rgb(client, pybullet, width: int, height: int, view: list[float], projection: list[float]) -> Tensor:
    """A frame: ``(height, width, 3)`` uint8, a view of the renderer's fresh RGBA buffer (strides
    ``(4 W, 4, 1)``; ``.contiguous()`` copies it); no segmentation mask is computed."""
    _, _, rgba, _, _ = client.getCameraImage(width, height, view, projection, renderer=pybullet.ER_TINY_RENDERER,
                                             flags=pybullet.ER_NO_SEGMENTATION_MASK, **LIGHT)
    rgba = torch.as_tensor(rgba) if not isinstance(rgba, Tensor) else rgba
    return rgba.reshape(height, width, 4)[..., :3]


def render_segmentation(client, pybullet, width: int, height: int, view: list[float], projection: list[float]) -> Tensor:
    """The segmentation mask: ``(height, width)`` int64, PyBullet's object and link encoding
    (``body + ((link + 1) << 24)``; -1 the background)."""
    _, _, _, _, mask = client.getCameraImage(width, height, view, projection, renderer=pybullet.ER_TINY_RENDERER,
                                             flags=pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, **LIGHT)
    return torch.as_tensor(mask, dtype=torch.int64).reshape(height, width)


def window_projection(projection: list[float], width: int, height: int, x0: int, y0: int, size: int) -> list[float]:
    """The OpenGL projection (16 floats, column-major) that renders the ``size`` x ``size``
    window at column ``x0``, row ``y0`` of a ``width`` x ``height`` frame: the clip-space x and
    y scaled by width / size and height / size and shifted by the window's offset."""
    m = [[projection[4 * c + r] for c in range(4)] for r in range(4)]  # row-major
    sx, sy = width / size, height / size
    cx, cy = (width - 2 * x0 - size) / size, -(height - 2 * y0 - size) / size  # image rows grow downward
    m[0] = [sx * a + cx * w for a, w in zip(m[0], m[3])]
    m[1] = [sy * a + cy * w for a, w in zip(m[1], m[3])]
    return [m[r][c] for c in range(4) for r in range(4)]
