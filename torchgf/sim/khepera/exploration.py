"""Random exploration for the Khepera: a persistent random walk that turns away from obstacles."""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from torchgf.robots.khepera import Khepera
from torchgf._checks import check_number

__all__ = ["RandomExploration"]

class RandomExploration:
    r"""Random exploration that avoids walls.

    A persistent random walk (the turn rate follows an Ornstein-Uhlenbeck process) at ``speed``;
    when a front IR sensor reads more than ``avoid_reading`` the robot turns on the spot away
    from the side that reads more, until the front is clear.

    Args:
        robot: the :class:`~torchgf.robots.Khepera` (for its wheel base).
        speed: the forward speed (m/s).
        turn_rate_std: the stationary spread of the random turn rate (rad/s).
        turn_persistence: the turn rate's correlation from one step to the next, in ``[0, 1)``.
        avoid_reading: the front IR reading above which the robot turns away.
        avoid_turn_rate: the turn rate (rad/s) while avoiding.
        seed: the seed of the random walk (a world's ``exploration_seed``: its own stream).

    Shape:
        - ``__call__``: IR readings ``(8,)`` -> wheel speeds ``(2,)`` (m/s).
    """

    def __init__(self, robot: Khepera, *, speed: float = 0.08, turn_rate_std: float = 1.0,
                 turn_persistence: float = 0.9, avoid_reading: float = 120.0, avoid_turn_rate: float = 2.0,
                 seed: int = 0) -> None:
        from torchgf._checks import ArgumentTypeError, check_int

        if not isinstance(robot, Khepera):
            raise ArgumentTypeError(f"robot must be a Khepera, got {type(robot).__name__}")
        seed = check_int(seed, "seed", low=0)
        speed = check_number(speed, "speed", low=0.0, high=robot.max_speed, low_open=True)
        turn_rate_std = check_number(turn_rate_std, "turn_rate_std", low=0.0, high=100.0)
        turn_persistence = check_number(turn_persistence, "turn_persistence", low=0.0, high=0.999999)
        avoid_turn_rate = check_number(avoid_turn_rate, "avoid_turn_rate", low=0.0, high=100.0, low_open=True)
        self.robot = robot
        self.speed = speed
        self.turn_rate_std = turn_rate_std
        self.turn_persistence = turn_persistence
        self.avoid_reading = check_number(avoid_reading, "avoid_reading", low=0.0, high=1023.0)
        self.avoid_turn_rate = avoid_turn_rate
        self._rng = np.random.default_rng(seed)
        self._turn = 0.0
        self._avoiding = 0.0  # the avoidance turn's sign while avoiding, else 0

    def __call__(self, ir: Tensor) -> Tensor:
        ir = torch.as_tensor(ir).reshape(-1)
        if ir.shape != (8,):
            raise ValueError(f"ir must hold the 8 IR readings, got shape {tuple(ir.shape)}")
        front = ir[:6].tolist()
        b = self.robot.wheel_base
        if max(front) > self.avoid_reading:
            if self._avoiding == 0.0:
                left, right = sum(front[:3]), sum(front[3:])
                self._avoiding = -1.0 if left > right else 1.0
                if left == right:
                    self._avoiding = 1.0 if self._rng.random() < 0.5 else -1.0
            w = self._avoiding * self.avoid_turn_rate
            return torch.tensor([-w * b / 2, w * b / 2], dtype=torch.float32)
        if self._avoiding != 0.0:  # just cleared: carry on turning the same way a little
            self._turn = self._avoiding * self.turn_rate_std
            self._avoiding = 0.0
        a = self.turn_persistence
        self._turn = a * self._turn + math.sqrt(1 - a * a) * self.turn_rate_std * self._rng.standard_normal()
        v, w = self.speed, self._turn
        return torch.tensor([v - w * b / 2, v + w * b / 2], dtype=torch.float32)
