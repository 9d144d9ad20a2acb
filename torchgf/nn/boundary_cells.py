r"""Boundary-vector cells from touch (beyond Strösslin et al. 2002): the proximity sensors' contacts
turned allocentric by a :class:`~torchgf.nn.GainField` (Pugach et al. 2019) with the head
direction, as in Bicanski & Burgess 2018 (eLife 7:e33752); each unit is tuned to a boundary at a
distance and an allocentric direction, as boundary-vector cells are (Hartley et al. 2000).

The functional forms are in :mod:`torchgf.functional.boundary_cells`.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_floating, check_number, check_size, check_tensor
from torchgf.functional.boundary_cells import (
    allocentric_transform_weights,
    contact_distance,
    egocentric_boundary_code,
    head_direction_code,
    preferred_directions,
)
from torchgf.nn.gain_field import GainField
from torchgf.nn.sensory_cells import SensoryCells
from torchgf.robots.khepera import IR_CURVE_DISTANCES_M, IR_CURVE_READINGS

__all__ = ["KHEPERA_SENSOR_DIRECTIONS_DEG", "AllocentricTactileCells", "BoundaryVectorCells"]

#: The directions the Khepera's eight IR sensors face (degrees, 0 = forward, counter-clockwise),
#: as the shipped URDF places them (a test reads them back from it): written here so that the
#: model needs no URDF parser.
KHEPERA_SENSOR_DIRECTIONS_DEG = (85.0, 45.0, 0.0, 0.0, -45.0, -85.0, 180.0, 180.0)


def _half_maximum_concentration(spacing: float) -> float:
    """The von Mises kappa whose tuning falls to half its peak at ``spacing`` (rad) from it."""
    return math.log(2.0) / (1.0 - math.cos(spacing))


class BoundaryVectorCells(nn.Module):
    r"""Boundary-vector cells from the proximity sensors and the head direction.

    Each sensor's scaled reading becomes a contact distance (the response curve inverted,
    :func:`~torchgf.functional.boundary_cells.contact_distance`) and an egocentric boundary code
    ``X`` (sensor x preferred distance); the head direction becomes a code ``Y`` over
    ``n_directions`` units; the gain field :attr:`transform` gives
    ``Z_k = sum_ij W_ijk X_i Y_j``, the rates of ``n_directions x n_distances`` cells, cell
    ``k * n_distances + m`` tuned to a boundary in allocentric direction ``2 pi k / n_directions``
    at distance ``preferred_distances[m]`` from the sensor.

    The gain field's weights are set, not learned: the transform is the sum of two angles, known
    geometry, and learning it would need a teacher of the allocentric bearing that the robot does
    not sense (:func:`~torchgf.functional.boundary_cells.allocentric_transform_weights`); they are
    frozen (``requires_grad=False``).

    Args:
        sensor_directions_deg: the directions the sensors face (degrees, 0 = forward,
            counter-clockwise); default the Khepera's eight.
        n_directions: allocentric directions, and head-direction units. 16 (22.5 degrees) is
            half the 45 degree spacing of the Khepera's front sensors, so that neighbouring
            sensors' bearings drive different cells.
        n_distances: preferred distances, evenly from the response curve's first distance to
            ``max_distance``.
        max_distance: the farthest preferred distance (m); 0.05 is the Khepera I's IR range.
        concentration: the von Mises kappa of the direction tunings (head direction and
            allocentric); ``None``: the tuning falls to half its peak at the neighbouring unit's
            direction, so that the units tile the circle.
        curve_distances, curve_readings, max_reading: the sensors' response curve (m, raw
            readings, full scale); default the Khepera's (:mod:`torchgf.robots.khepera`).

    Attributes:
        transform: the :class:`~torchgf.nn.GainField` ``(n_sensors * n_distances, n_directions,
            n_directions * n_distances)``, ``mode="full"``, no bias, its weights set and frozen.
        preferred_distances: buffer ``(n_distances,)`` (m); distance_width: the distance
            tunings' standard deviation (m), neighbouring tunings cross at half maximum.
        preferred_directions: buffer ``(n_directions,)`` (rad).

    Shape:
        - forward: proximity ``(B, S)`` scaled to ``[0, 1]``, heading ``(B,)`` (rad) ->
          ``(B, n_directions * n_distances)``, each rate in ``[0, c]`` with ``c`` the number of
          sensors facing one direction (two on the Khepera, front and back).

    Examples:
        >>> cells = BoundaryVectorCells()
        >>> proximity = torch.zeros(1, 8)
        >>> proximity[0, 2] = 0.4  # the forward sensor reads a boundary
        >>> rates = cells(proximity, torch.tensor([math.pi / 2]))  # heading north
        >>> int(rates.view(16, 5).sum(-1).argmax())  # the cells tuned to north (direction 4 of 16)
        4
    """

    def __init__(self, sensor_directions_deg: Sequence[float] = KHEPERA_SENSOR_DIRECTIONS_DEG, n_directions: int = 16,
                 n_distances: int = 5, max_distance: float = 0.05, concentration: Optional[float] = None, *,
                 curve_distances: Sequence[float] = IR_CURVE_DISTANCES_M,
                 curve_readings: Sequence[float] = IR_CURVE_READINGS, max_reading: float = 1023.0,
                 device=None, dtype=None) -> None:
        super().__init__()
        directions = [check_number(v, f"sensor_directions_deg[{i}]") for i, v in enumerate(sensor_directions_deg)]
        check_size(len(directions), "len(sensor_directions_deg)", 1024)
        self.n_directions = check_size(n_directions, "n_directions", 360)
        self.n_distances = check_size(n_distances, "n_distances", 100)
        if len(curve_distances) != len(curve_readings) or len(curve_distances) < 2:
            raise ValueError(f"curve_distances and curve_readings must be two lists of one length >= 2, got "
                             f"{len(curve_distances)} and {len(curve_readings)} values")
        self.max_distance = check_number(max_distance, "max_distance", low=float(curve_distances[0]), low_open=True)
        spacing = 2 * math.pi / self.n_directions
        self.concentration = (_half_maximum_concentration(spacing) if concentration is None
                              else check_number(concentration, "concentration", low=0.0))
        self.max_reading = check_number(max_reading, "max_reading", low=0.0, low_open=True)
        factory = {"device": device, "dtype": dtype or torch.get_default_dtype()}
        self.n_sensors = len(directions)
        self.register_buffer("sensor_directions", torch.tensor(directions, **factory).deg2rad(), persistent=False)
        self.register_buffer("curve_distances", torch.tensor([float(v) for v in curve_distances], **factory),
                             persistent=False)
        self.register_buffer("curve_readings", torch.tensor([float(v) for v in curve_readings], **factory),
                             persistent=False)
        self.register_buffer("preferred_distances",
                             torch.linspace(float(curve_distances[0]), self.max_distance, self.n_distances, **factory),
                             persistent=False)
        self.register_buffer("preferred_directions", preferred_directions(self.n_directions, **factory),
                             persistent=False)
        step = (self.max_distance - float(curve_distances[0])) / max(self.n_distances - 1, 1)
        self.distance_width = step / (2 * math.sqrt(2 * math.log(2)))  # FWHM = one spacing
        self.transform = GainField(self.n_sensors * self.n_distances, self.n_directions,
                                   self.n_directions * self.n_distances, bias=False, **factory)
        self.reset_parameters()

    @property
    def n_cells(self) -> int:
        """The number of boundary-vector cells, ``n_directions * n_distances``."""
        return self.n_directions * self.n_distances

    @torch.no_grad()
    def reset_parameters(self) -> None:
        """Set the gain field's weights to the sum of angles (and freeze them)."""
        w = allocentric_transform_weights(self.sensor_directions, self.n_distances, self.n_directions,
                                          self.n_directions, self.concentration)
        self.transform.weight.copy_(w)
        self.transform.weight_ijk.requires_grad_(False)

    def egocentric_code(self, proximity: Tensor) -> Tensor:
        """``(B, S)`` scaled proximity -> ``(B, S * n_distances)``, the gain field's first input."""
        distance = contact_distance(proximity, self.curve_distances, self.curve_readings, self.max_reading)
        return egocentric_boundary_code(distance, self.preferred_distances, self.distance_width)

    def head_direction(self, heading: Tensor) -> Tensor:
        """``(B,)`` heading (rad) -> ``(B, n_directions)``, the gain field's second input (sums to 1)."""
        return head_direction_code(heading, self.n_directions, self.concentration)

    def forward(self, proximity: Tensor, heading: Tensor) -> Tensor:
        check_tensor(proximity, "proximity", ndim=2, last=self.n_sensors, dims=f"(B, {self.n_sensors})")
        check_tensor(heading, "heading", ndim=1, dims=f"({proximity.shape[0]},)")
        check_floating(proximity, "proximity")
        check_floating(heading, "heading")
        if heading.shape[0] != proximity.shape[0]:
            raise ValueError(f"proximity and heading must share the batch size, got {tuple(proximity.shape)} "
                             f"and {tuple(heading.shape)}")
        dtype = self.transform.weight_ijk.dtype
        return self.transform(self.egocentric_code(proximity.to(dtype)), self.head_direction(heading.to(dtype)))

    def check_input(self, proximity: Tensor, heading: Tensor) -> None:
        """The value check where sensor data enters (a model's entry points): finite values, and
        proximity scaled to ``[0, 1]``."""
        check_finite(heading, "heading")
        check_finite(proximity, "proximity")
        if bool(((proximity < 0) | (proximity > 1)).any()):
            raise ValueError(f"proximity must hold values scaled to [0, 1] (see scale_proximity), got values in "
                             f"[{float(proximity.min()):g}, {float(proximity.max()):g}]")

    def extra_repr(self) -> str:
        return (f"n_sensors={self.n_sensors}, n_directions={self.n_directions}, n_distances={self.n_distances}, "
                f"max_distance={self.max_distance:g}, concentration={self.concentration:.4g}")


class AllocentricTactileCells(SensoryCells):
    r"""Tactile cells over boundary-vector cells: each stores the rates of a
    :class:`BoundaryVectorCells` population at its creation and fires by eq. (1) of Strösslin
    et al. 2002, so that it is tuned to the boundaries it touched, at their distances and
    allocentric directions, whatever the heading it touches them from.

    Args:
        n_inputs: the number of boundary-vector cells (:attr:`BoundaryVectorCells.n_cells`, 80
            by default).
        sigma: the tuning width of eq. (1), in boundary-vector-cell rate units. 0.016 puts the
            half maximum (``sigma * sqrt(2 ln 2)``) at the eq.-(1) distance, 0.018 to 0.020,
            between the code of one contact and that of the same contact turned by one direction
            unit (22.5 degrees), at every distance of the Khepera's response curve: a contact one
            direction off fires at about half.
        capacity: cells preallocated.
    """

    def __init__(self, n_inputs: int = 80, sigma: float = 0.016, capacity: int = 64, *, device=None,
                 dtype=None) -> None:
        super().__init__(n_inputs, sigma, capacity, device=device, dtype=dtype)

    def _check_values(self, x: Tensor, name: str) -> None:
        super()._check_values(x, name)
        if bool((x < 0).any()):
            raise ValueError(f"{name} must hold boundary-vector-cell rates (>= 0), got a minimum of {float(x.min()):g}")
