"""The metrics of TH's target readings (torchgf.experiments.target_reading.reading_metrics)."""

from __future__ import annotations

import math

import torch

from torchgf.experiments.target_reading import TargetReading, reading_metrics


def _reading(lengths_px: list[float], error_deg: float) -> TargetReading:
    """Targets whose true direction is ``lengths_px`` long along +x, read ``error_deg`` off it."""
    n = len(lengths_px)
    a = math.radians(error_deg)
    true = torch.tensor(lengths_px, dtype=torch.float64)[:, None] * torch.tensor([[1.0, 0.0]], dtype=torch.float64)
    read = torch.tensor([[math.cos(a), math.sin(a)]], dtype=torch.float64).expand(n, 2)
    return TargetReading(proximity=torch.full((n,), 0.5, dtype=torch.float64), orientation_rad=torch.full((n,), a),
                         orientation_px=read, mutual_centre=torch.zeros(n, 2), target_px=torch.zeros(n, 2),
                         true_px=torch.zeros(n, 2), true_distance_m=torch.arange(n, dtype=torch.float64),
                         true_direction_px=true, touched=torch.zeros(n, dtype=torch.bool))


def test_targets_closer_than_the_direction_floor_are_not_oriented():
    r = _reading([0.5, 1.5, 2.5, 3.5], 10.0)
    at_one = reading_metrics(r)
    assert at_one["n_targets_oriented"] == 3 and at_one["n_targets"] == 4
    assert abs(at_one["orientation_error_deg_median"] - 10.0) < 1e-6
    # a camera twice as fine passes its scale: the floor is 2 of its pixels, the same targets' angle
    assert reading_metrics(r, min_direction_px=2.0)["n_targets_oriented"] == 2
    assert reading_metrics(r, min_direction_px=4.0)["orientation_error_deg_median"] is None
