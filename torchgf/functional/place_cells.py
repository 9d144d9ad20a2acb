"""Place cells of Strösslin et al. 2002, section 3.3: eq. (5), the idiothetic (path-integration)
rate, and the read-outs of a place code (population vector, spread ``sigma_pc`` and activity
``act_pc`` of eq. 6)."""

from __future__ import annotations

import torch
from torch import Tensor

from torchgf.functional._checks import check_same_device, check_tensor
from torchgf.functional._numbers import check_number

__all__ = [
    "allothetic_place_rate",
    "idiothetic_place_rate",
    "place_code_spread",
    "population_activity",
    "population_vector",
]


def allothetic_place_rate(visual_term: Tensor, tactile_term: Tensor, gates: Tensor) -> Tensor:
    r"""Eq. (5): ``g_VC * visual_term + g_TC * tactile_term``.

    Args:
        visual_term: ``(B, N)`` each place cell's weighted mean view-cell input (eq. 3 form).
        tactile_term: ``(B, N)`` its weighted mean tactile-cell input.
        gates: ``(B, 2)`` or ``(2,)``, the gate values ``(g_VC, g_TC)``.
    Returns:
        ``(B, N)``.
    """
    check_tensor(visual_term, "visual_term", ndim=2, dims="(B, N)")
    check_tensor(tactile_term, "tactile_term", ndim=2, dims="(B, N)")
    check_tensor(gates, "gates", ndim=(1, 2), last=2, dims="(B, 2) or (2,)")
    if visual_term.shape != tactile_term.shape:
        raise ValueError(f"visual_term {tuple(visual_term.shape)} and tactile_term {tuple(tactile_term.shape)} "
                         "must have the same shape")
    gates = gates if gates.ndim == 2 else gates[None]
    return torch.addcmul(tactile_term * gates[:, 1:], visual_term, gates[:, :1])


def idiothetic_place_rate(position: Tensor, centres: Tensor, sigma: float) -> Tensor:
    r"""Gaussian tuning to the path-integrated position: ``exp(-|p - c_i|^2 / (2 sigma^2))``.

    Args:
        position: ``(B, 2)`` the odometry position (m).
        centres: ``(N, 2)`` the field centres (m).
        sigma: the field width (m, > 0).
    Returns:
        ``(B, N)`` rates in ``(0, 1]``.
    """
    check_tensor(position, "position", ndim=2, last=2, dims="(B, 2)")
    check_tensor(centres, "centres", ndim=2, last=2, dims="(N, 2)")
    check_same_device("position", position, "centres", centres)
    check_number(sigma, "sigma", low=0.0, low_open=True)
    d2 = (position[:, None, :].to(centres.dtype) - centres[None]).square().sum(-1)
    return torch.exp(-d2 / (2 * sigma**2))


def _check_code(activity: Tensor, centres: Tensor) -> None:
    check_tensor(activity, "activity", ndim=2, dims="(B, N)")
    check_tensor(centres, "centres", ndim=2, dims="(N, 2)")
    if activity.shape[1] != centres.shape[0]:
        raise ValueError(f"activity has {activity.shape[1]} cells but centres has {centres.shape[0]}")
    check_same_device("activity", activity, "centres", centres)


def _weights(activity: Tensor, threshold: float) -> Tensor:
    if not 0 <= threshold < 1:
        raise ValueError(f"threshold must lie in [0, 1), got {threshold}")
    activity = activity.clamp_min(0)
    if threshold == 0:
        return activity
    peak = activity.amax(-1, keepdim=True)
    return (activity - threshold * peak).clamp_min(0)


def population_vector(activity: Tensor, centres: Tensor, *, threshold: float = 0.0) -> Tensor:
    r"""The position a place code stands for: ``sum_i a_i c_i / sum_i a_i``.

    Args:
        activity: ``(B, N)`` non-negative place-cell rates.
        centres: ``(N, 2)`` the cells' field centres (m).
        threshold: only the activity above ``threshold * max_i r_i`` counts
            (``a_i = max(r_i - threshold * max r, 0)``); 0 keeps every cell.
    Returns:
        ``(B, 2)`` positions (m); the mean of the centres where all activity is zero.
    """
    _check_code(activity, centres)
    a = _weights(activity, threshold)
    total = a.sum(-1, keepdim=True)
    flat = total <= 0
    a = torch.where(flat, torch.ones_like(a), a)
    return (a @ centres) / a.sum(-1, keepdim=True)


def place_code_spread(activity: Tensor, centres: Tensor, *, threshold: float = 0.0) -> tuple[Tensor, Tensor]:
    r"""The spread of a place code around its centre of mass (``sigma_pc`` of eq. 6).

    ``sigma_pc = sqrt(sum_i a_i |c_i - m|^2 / sum_i a_i)``, with ``m`` the centre of mass
    (the population vector) and ``a_i`` the activities (above ``threshold * max``).

    Args:
        activity: ``(B, N)`` non-negative rates.
        centres: ``(N, 2)`` field centres (m).
    Returns:
        ``(sigma_pc (B,), centre_of_mass (B, 2))``, both in m.
    """
    _check_code(activity, centres)
    a = _weights(activity, threshold)
    total = a.sum(-1, keepdim=True)
    a = torch.where(total <= 0, torch.ones_like(a), a)
    total = a.sum(-1, keepdim=True)
    com = (a @ centres) / total
    sq = (centres[None] - com[:, None]).square().sum(-1)  # (B, N)
    spread = ((a * sq).sum(-1) / total[:, 0]).clamp_min(0).sqrt()
    return spread, com


def population_activity(activity: Tensor) -> Tensor:
    """The mean rate of the population (``act_pc`` of eq. 6): ``(B, N)`` -> ``(B,)``."""
    check_tensor(activity, "activity", ndim=2, dims="(B, N)")
    if activity.shape[1] == 0:
        return activity.new_zeros(activity.shape[0])
    return activity.mean(-1)
