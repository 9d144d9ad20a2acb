"""What the Khepera world returns at a step: :class:`KheperaObservation` (the robot's senses and
the ground truth beside them)."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

__all__ = ["KheperaObservation"]


@dataclass
class KheperaObservation:
    """What the robot senses at one step (and the ground truth beside it).

    Attributes:
        image: ``(H, W)`` digital grey image in ``[0, 1]`` (after the sensor), or None when the
            world does not render.
        brightness: the mean pixel value of ``image`` (``rV`` of the gating network; 0 without rendering).
        ir: ``(8,)`` infrared readings, 0 .. 1023.
        odometry: ``(3,)`` the dead-reckoned pose ``(x, y, theta)`` (m, rad).
        pose: ``(3,)`` the true pose.
        light_on: whether the illumination is on.
        obstacle_distance: the true distance from the body's edge to the nearest wall or object (m).
        collided: whether the last move was refused because it would have entered an obstacle.
    """

    image: Tensor | None
    brightness: float
    ir: Tensor
    odometry: Tensor
    pose: Tensor
    light_on: bool
    obstacle_distance: float
    collided: bool = False
