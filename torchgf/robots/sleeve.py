"""The skin sleeve's geometry, in one place: the paper's 250 x 320 mm sheet wrapped once around
the JACO's upper arm (link_2) as a cylinder, its taxel grid, and the nearest point of it to any
point. Pure functions of the skin frame (link ``skin``, see :mod:`torchgf.robots.jaco`): origin at
the sleeve's centre on the arm's axis, z along the arm from the shoulder toward the elbow, y toward
the camera (the front); a point of the sleeve is ``(r sin phi, r cos phi, s)``, ``s`` m along z in
``[-L/2, L/2]``, ``phi`` rad around z from +y toward +x. The URDF's ``skin`` cylinder holds the
same radius and length (checked in the tests)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from torchgf._checks import check_number

__all__ = ["SKIN_LENGTH", "SKIN_RADIUS", "TAXEL_COLUMNS", "TAXEL_ROWS", "Sleeve", "sleeve_nearest_points", "taxel_grid",
           "taxel_surface_coordinates"]

SKIN_RADIUS = 0.25 / (2 * math.pi)  # m: the 250 mm sheet wraps once around the upper arm
SKIN_LENGTH = 0.32  # m along the upper arm
# The taxel grid every skin and the arm default to: 8 rows along the arm (40 mm apart, about 5 px
# in the image) x 12 columns around it (21 mm apart, so that those at +-15 and +-45 degrees face
# the camera: 32 touchable taxels where 2 columns gave the sleeve's two edges only).
TAXEL_ROWS = 8
TAXEL_COLUMNS = 12


@dataclass(frozen=True)
class Sleeve:
    """A skin sleeve: a cylinder of ``radius`` and ``length`` m around a link, carrying a ``rows x
    columns`` grid of cells (rows along the link, columns around it). The default is the paper's
    sheet on the JACO's upper arm with the grid above; every skin takes one."""

    rows: int = TAXEL_ROWS
    columns: int = TAXEL_COLUMNS
    radius: float = SKIN_RADIUS
    length: float = SKIN_LENGTH

    def __post_init__(self) -> None:
        for name in ("rows", "columns"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"Sleeve {name} must be an int >= 1, got {value!r}")
        for name in ("radius", "length"):
            check_number(getattr(self, name), f"Sleeve {name} (m)", low=0.0, low_open=True)

    @property
    def num_cells(self) -> int:
        """``rows * columns``."""
        return self.rows * self.columns


def taxel_surface_coordinates(rows: int, columns: int, length: float = SKIN_LENGTH) -> tuple[Tensor, Tensor]:
    """Where the taxels' centres lie on the sleeve: ``(s (T,) m, phi (T,) rad)``, ``T = rows x
    columns``, taxel ``t = row * columns + column``.

    Rows run along the arm (row 0 at the shoulder end), ``s = -L/2 + (row + 1/2) L / rows``.
    Columns run around it, ``phi = -pi + (column + 1/2) 2 pi / columns``: the sheet's seam is at
    the back (``phi = pi``, hidden from the camera), the grid symmetric about the front (``phi = 0``).
    With 2 columns the centres are at ``phi = -pi/2, +pi/2``: the sleeve's two edges in the image.
    float64.
    """
    if int(rows) != rows or int(columns) != columns or rows < 1 or columns < 1:
        raise ValueError(f"the taxel grid must be positive integers rows x columns, got {rows!r} x {columns!r}")
    if not length > 0:
        raise ValueError(f"length must be > 0 m, got {length}")
    row = torch.arange(int(rows), dtype=torch.float64).repeat_interleave(int(columns))
    column = torch.arange(int(columns), dtype=torch.float64).repeat(int(rows))
    s = -length / 2 + (row + 0.5) * length / rows
    phi = -math.pi + (column + 0.5) * 2 * math.pi / columns
    return s, phi


def taxel_grid(rows: int, columns: int, radius: float = SKIN_RADIUS, length: float = SKIN_LENGTH) -> tuple[Tensor, Tensor]:
    """The taxels of a ``rows x columns`` grid on the sleeve, in the skin frame.

    Args:
        rows: taxels along the arm; columns: taxels around it (see :func:`taxel_surface_coordinates`).
        radius, length: the sleeve's, metres.

    Returns:
        ``(positions (T, 3) m, normals (T, 3) unit, outward)``, float64.
    """
    if not radius > 0:
        raise ValueError(f"radius must be > 0 m, got {radius}")
    s, phi = taxel_surface_coordinates(rows, columns, length)
    normals = torch.stack([torch.sin(phi), torch.cos(phi), torch.zeros_like(phi)], dim=-1)
    positions = torch.stack([radius * torch.sin(phi), radius * torch.cos(phi), s], dim=-1)
    return positions, normals


def sleeve_nearest_points(local: Tensor, radius: float, length: float) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
    """The nearest point of the sleeve's surface (its lateral cylinder, ``s`` in ``[-L/2, L/2]``)
    to skin-frame points ``local`` ``(..., 3)`` m.

    Returns:
        ``(distance (...,) m, negative inside the sleeve; point (..., 3) m; outward normal (..., 3);
        s (...,) m; phi (...,) rad)``, all in the skin frame.
    """
    half = length / 2
    s = local[..., 2].clamp(-half, half)
    phi = torch.atan2(local[..., 0], local[..., 1])
    rho = torch.hypot(local[..., 0], local[..., 1])
    normal = torch.stack([torch.sin(phi), torch.cos(phi), torch.zeros_like(phi)], dim=-1)
    nearest = torch.cat([radius * normal[..., :2], s[..., None]], dim=-1)
    distance = (local - nearest).norm(dim=-1)
    inside = (rho < radius) & (local[..., 2].abs() <= half)
    return torch.where(inside, -distance, distance), nearest, normal, s, phi
