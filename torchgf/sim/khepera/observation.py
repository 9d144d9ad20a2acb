"""What the Khepera world returns at a step (:class:`KheperaObservation`), and the seeds of its
independent random streams (:func:`stream_seeds`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from torch import Tensor

__all__ = ["STREAMS", "KheperaObservation", "stream_seeds"]

STREAMS = ("camera", "ir", "wheel_slip", "light", "start", "exploration")


def stream_seeds(seed: int) -> dict[str, int]:
    """The seeds of the world's independent random streams (:data:`STREAMS`), derived from ``seed``."""
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    children = np.random.SeedSequence(int(seed)).spawn(len(STREAMS))
    return {name: int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for name, c in zip(STREAMS, children)}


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
