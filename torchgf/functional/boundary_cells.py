r"""Touch that says where (beyond Strösslin et al. 2002): IR contacts as an allocentric boundary code.

A contact read by a proximity sensor is a boundary at a distance (the inverse of the sensor's
response curve) and at an egocentric bearing (the direction the sensor faces). Adding the head
direction turns that bearing allocentric; the sum of angles is computed as a gain field
(Pugach et al. 2019, eq. 1; Bicanski & Burgess 2018, eLife 7:e33752): an egocentric boundary code
``X`` (sensor x distance) times a head-direction code ``Y`` gives the allocentric boundary code
``Z_k = sum_ij W_ijk X_i Y_j``, whose units are tuned, as boundary-vector cells are (Hartley et al.
2000), to a boundary at a distance and an allocentric direction. The functions here build the two
codes and the weights; :class:`torchgf.nn.BoundaryVectorCells` holds them in a
:class:`~torchgf.nn.GainField`.

Angles are in rad, counter-clockwise; an allocentric direction ``alpha`` is measured from the world
x axis, an egocentric bearing from the robot's forward axis, so ``alpha = bearing + heading``.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torchgf._checks import check_floating, check_number, check_tensor

__all__ = ["allocentric_transform_weights", "contact_distance", "egocentric_boundary_code",
           "head_direction_code", "preferred_directions", "von_mises_tuning"]


def preferred_directions(n: int, *, device=None, dtype=None) -> Tensor:
    """``(n,)`` directions evenly around the circle, ``2 pi k / n`` (rad), the first at 0."""
    return torch.arange(n, device=device, dtype=dtype or torch.get_default_dtype()) * (2 * math.pi / n)


def von_mises_tuning(angle: Tensor, concentration: float) -> Tensor:
    r"""A circular tuning curve of peak 1: ``exp(kappa (cos(angle) - 1))``, any shape (rad)."""
    return torch.exp(concentration * (torch.cos(angle) - 1.0))


def contact_distance(proximity: Tensor, curve_distances: Tensor, curve_readings: Tensor,
                     max_reading: float = 1023.0) -> Tensor:
    """The distance (m) of the boundary each proximity sensor reads: the response curve inverted.

    Args:
        proximity: ``(B, S)`` scaled readings in ``[0, 1]`` (reading / ``max_reading``).
        curve_distances: ``(C,)`` increasing distances (m) of the response curve.
        curve_readings: ``(C,)`` the readings there (decreasing, raw units).
        max_reading: the full-scale reading.
    Returns:
        ``(B, S)`` distances (m), linear interpolation on the curve, clamped to its ends (a noisy
        reading below the curve's last point reads as the last distance); ``inf`` where the
        reading is 0 (nothing in range).
    """
    check_tensor(proximity, "proximity", ndim=2, dims="(B, S)")
    check_floating(proximity, "proximity")
    check_tensor(curve_distances, "curve_distances", ndim=1, dims="(C,)")
    check_tensor(curve_readings, "curve_readings", ndim=1, last=curve_distances.shape[0],
                 dims=f"({curve_distances.shape[0]},)")
    check_number(max_reading, "max_reading", low=0.0, low_open=True)
    # the curve with readings increasing, for searchsorted
    readings = (curve_readings / max_reading).flip(0).to(proximity)
    distances = curve_distances.flip(0).to(proximity)
    p = proximity.clamp(float(readings[0]), float(readings[-1]))
    i = torch.searchsorted(readings, p.contiguous(), right=True).clamp(1, readings.shape[0] - 1)
    r0, r1, d0, d1 = readings[i - 1], readings[i], distances[i - 1], distances[i]
    d = d0 + (d1 - d0) * (p - r0) / (r1 - r0)
    return torch.where(proximity > 0, d, torch.full_like(d, math.inf))


def egocentric_boundary_code(distance: Tensor, preferred_distances: Tensor, distance_width: float) -> Tensor:
    """The egocentric boundary code: per sensor, Gaussian tuning to the contact's distance.

    Args:
        distance: ``(B, S)`` contact distances (m; ``inf``: no contact, code 0).
        preferred_distances: ``(M,)`` the units' preferred distances (m).
        distance_width: the Gaussians' standard deviation (m).
    Returns:
        ``(B, S * M)``, unit ``s * M + m`` = ``exp(-(d_s - rho_m)^2 / (2 w^2))``, in ``[0, 1]``.
    """
    check_tensor(distance, "distance", ndim=2, dims="(B, S)")
    check_tensor(preferred_distances, "preferred_distances", ndim=1, dims="(M,)")
    check_number(distance_width, "distance_width", low=0.0, low_open=True)
    finite = torch.isfinite(distance)
    d = torch.where(finite, distance, torch.zeros_like(distance))
    code = torch.exp(-0.5 * ((d[..., None] - preferred_distances.to(d)) / distance_width) ** 2)
    code = torch.where(finite[..., None], code, torch.zeros_like(code))
    return code.flatten(-2)


def head_direction_code(heading: Tensor, n_directions: int, concentration: float) -> Tensor:
    """A head-direction code: von Mises tuning over ``n_directions`` preferred directions,
    normalised to sum 1 over them (so that a gain field reading it adds no gain of its own).

    Args:
        heading: ``(B,)`` the heading (rad, any winding).
        n_directions: the number of head-direction units.
        concentration: kappa of :func:`von_mises_tuning`.
    Returns:
        ``(B, n_directions)``.
    """
    check_tensor(heading, "heading", ndim=1, dims="(B,)")
    check_floating(heading, "heading")
    check_number(concentration, "concentration", low=0.0)
    h = preferred_directions(n_directions, device=heading.device, dtype=heading.dtype)
    code = von_mises_tuning(heading[:, None] - h, concentration)
    return code / code.sum(-1, keepdim=True)


def allocentric_transform_weights(sensor_directions: Tensor, n_distances: int, n_head_directions: int,
                                  n_directions: int, concentration: float) -> Tensor:
    r"""The gain field's weights that add a sensor's bearing and the head direction.

    ``W[(k, m'), (s, m), j] = [m = m'] exp(kappa (cos(alpha_k - phi_s - h_j) - 1))``: the
    egocentric unit (sensor ``s`` facing ``phi_s``, distance ``m``) times the head-direction unit
    ``h_j`` drives the allocentric units at distance ``m`` whose direction ``alpha_k`` is near
    ``phi_s + h_j``.

    Args:
        sensor_directions: ``(S,)`` the directions the sensors face (rad, 0 = forward).
        n_distances: M, the preferred distances per direction.
        n_head_directions: J, the head-direction units (preferred directions ``2 pi j / J``).
        n_directions: K, the allocentric directions (``2 pi k / K``).
        concentration: kappa of the allocentric tuning (:func:`von_mises_tuning`).
    Returns:
        ``(K * M, S * M, J)``, the (out, in1, in2) layout of :class:`~torchgf.nn.GainField`'s
        :attr:`weight`; output unit ``k * M + m``.
    """
    check_tensor(sensor_directions, "sensor_directions", ndim=1, dims="(S,)")
    check_number(concentration, "concentration", low=0.0)
    s = sensor_directions.shape[0]
    dtype = sensor_directions.dtype if sensor_directions.is_floating_point() else torch.get_default_dtype()
    phi = sensor_directions.to(dtype)
    h = preferred_directions(n_head_directions, device=phi.device, dtype=dtype)
    alpha = preferred_directions(n_directions, device=phi.device, dtype=dtype)
    angular = von_mises_tuning(alpha[:, None, None] - phi[None, :, None] - h[None, None, :], concentration)  # (K, S, J)
    same = torch.eye(n_distances, device=phi.device, dtype=dtype)  # (M', M)
    w = angular[:, None, :, None, :] * same[None, :, None, :, None]  # (K, M', S, M, J)
    return w.reshape(n_directions * n_distances, s * n_distances, n_head_directions)
