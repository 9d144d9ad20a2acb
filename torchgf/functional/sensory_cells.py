"""Sensory cells of Strösslin et al. 2002, section 3.1: eq. (1) and the proximity scaling.

Eq. (1), a Gaussian of the mean absolute difference between the current input ``x`` and the
values ``w_i`` a cell stored at its creation: ``r_i = exp(-(1/N sum_j |w_ij - x_j|)^2 / (2 sigma^2))``.
"""

from __future__ import annotations

import torch
from torch import Tensor

from torchgf._checks import check_finite, check_floating, check_number, check_tensor

__all__ = ["scale_proximity", "sensory_cell_activity"]


def sensory_cell_activity(x: Tensor, stored: Tensor, sigma: float) -> Tensor:
    r"""Eq. (1): ``exp(-(mean_j |stored_ij - x_j|)^2 / (2 sigma^2))``.

    Args:
        x: ``(B, D)`` the current sensor values.
        stored: ``(N, D)`` the values stored at each cell's creation (its weights ``w_ij``).
        sigma: the tuning width, in the units of the inputs (> 0).
    Returns:
        ``(B, N)`` activities in ``(0, 1]`` (1 where the input equals the stored values).
    """
    check_tensor(x, "x", ndim=2, dims="(B, D)")
    check_tensor(stored, "stored", ndim=2, dims="(N, D)")
    if x.shape[1] != stored.shape[1]:
        raise ValueError(f"x has {x.shape[1]} sensor values per sample but the cells store {stored.shape[1]} "
                         f"(x {tuple(x.shape)}, stored {tuple(stored.shape)})")
    check_number(sigma, "sigma", low=0.0, low_open=True)
    if stored.shape[0] == 0:
        return x.new_zeros(x.shape[0], 0)
    # exp(-(d / D)^2 / (2 sigma^2)) with d the L1 distance; in place unless autograd records the graph
    distance = torch.cdist(x, stored, p=1)
    scale = -1.0 / (2.0 * (x.shape[1] * sigma) ** 2)
    if torch.is_grad_enabled() and (x.requires_grad or stored.requires_grad):
        return distance.square().mul(scale).exp()
    return distance.square_().mul_(scale).exp_()


def scale_proximity(readings: Tensor, max_reading: float = 1023.0) -> Tensor:
    """Infrared proximity readings (10-bit, 0 .. 1023, higher = closer) scaled to ``[0, 1]``.

    Args:
        readings: ``(..., 8)`` raw readings.
        max_reading: the full-scale reading (1023 for the Khepera's 10-bit converter).
    """
    check_tensor(readings, "readings")
    check_floating(readings, "readings")
    check_number(max_reading, "max_reading", low=0.0, low_open=True)
    check_finite(readings, "readings")
    return (readings / max_reading).clamp(0.0, 1.0)
