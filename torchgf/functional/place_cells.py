"""Place cells of Strösslin et al. 2002, section 3.3: eq. (5), the idiothetic (path-integration)
rate, and the read-outs of a place code (population vector, spread ``sigma_pc`` and activity
``act_pc`` of eq. 6)."""

from __future__ import annotations

import torch
from torch import Tensor

from torchgf._checks import check_number, check_same_device, check_tensor

__all__ = [
    "allothetic_place_rate",
    "idiothetic_place_rate",
    "place_code_moments",
    "place_code_readout",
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
    return _allothetic_place_rate(visual_term, tactile_term, gates)


def _allothetic_place_rate(visual_term: Tensor, tactile_term: Tensor, gates: Tensor) -> Tensor:
    """:func:`allothetic_place_rate` without its shape checks (the kernel a learning loop calls)."""
    gates = gates if gates.ndim == 2 else gates[None]
    return torch.addcmul(tactile_term * gates[:, 1:], visual_term, gates[:, :1])


def _above_peak_fraction(activity: Tensor, threshold: float) -> Tensor:
    """``max(r_i - threshold * max_k r_k, 0)`` of a code ``(B, N)`` clipped at 0 (a new tensor):
    the read-out's activity above a fraction of each row's peak."""
    a = activity.clamp_min(0)
    if threshold > 0:
        a = a.sub_(threshold * a.amax(-1, keepdim=True)).clamp_min_(0)
    return a


def _own_scale(term: Tensor, threshold: float) -> Tensor:
    """A modality's term of eq. (5), ``(B, N)``, read on its own scale (beyond the paper; the
    model's ``combination="normalised"``): the part above ``threshold`` of each row's peak, as a
    unit mass over the cells (a row with none stays 0). The kernel, unchecked."""
    above = _above_peak_fraction(term, threshold)
    total = above.sum(-1, keepdim=True)
    return torch.where(total > 0, above / total.clamp_min(torch.finfo(term.dtype).tiny), above)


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
    check_same_device(position, "position", centres, "centres")
    check_number(sigma, "sigma", low=0.0, low_open=True)
    p = position.to(centres.dtype)
    if centres.shape[0] < 1000:
        # the difference form: as fast below 1000 cells (measured), and the bits the experiments
        # (a few hundred cells) were validated with
        d2 = (p[:, None, :] - centres[None]).square().sum(-1)
        return torch.exp(-d2 / (2 * sigma**2))
    # |p|^2 - 2 p.c + |c|^2 in one addmm: no (B, N, 2) temporaries (3-45x faster at B >= 16 from
    # N = 1000, measured); equal to the difference form within 4e-6 in float32, clamped at 0
    # against the rounding of the cancellation
    d2 = torch.addmm(centres.square().sum(-1)[None], p, centres.T, alpha=-2)
    d2 = d2.add_(p.square().sum(-1, keepdim=True)).clamp_min_(0)
    return d2.div_(-2 * sigma**2).exp_()


def _check_code(activity: Tensor, centres: Tensor) -> None:
    check_tensor(activity, "activity", ndim=2, dims="(B, N)")
    check_tensor(centres, "centres", ndim=2, dims="(N, 2)")
    if activity.shape[1] != centres.shape[0]:
        raise ValueError(f"activity has {activity.shape[1]} cells but centres has {centres.shape[0]}")
    check_same_device(activity, "activity", centres, "centres")


def place_code_moments(centres: Tensor) -> Tensor:
    """``(N, 4)``: ``(c_x, c_y, |c|^2, 1)`` of each field centre, what :func:`place_code_readout` sums."""
    check_tensor(centres, "centres", ndim=2, last=2, dims="(N, 2)")
    return torch.cat([centres, centres.square().sum(-1, keepdim=True), torch.ones_like(centres[:, :1])], -1)


def place_code_readout(activity: Tensor, moments: Tensor, *, threshold: float = 0.0) -> tuple[Tensor, Tensor, Tensor]:
    r"""Population vector, spread (``sigma_pc`` of eq. 6) and activity (``act_pc``) in one product.

    With ``a_i = max(r_i - threshold * max_k r_k, 0)`` (``r`` clipped at 0): the position
    ``m = sum a_i c_i / sum a_i``, the spread ``sqrt(sum a_i |c_i - m|^2 / sum a_i)`` computed as
    ``sqrt(sum a |c|^2 / sum a - |m|^2)`` (one ``(B, N) @ (N, 4)`` product), and the mean rate. A
    silent code (all ``a_i = 0``) counts every cell alike.

    Args:
        activity: ``(B, N)`` place-cell rates.
        moments: ``(N, 4)`` from :func:`place_code_moments` (a module caches them).
        threshold: in ``[0, 1)``; 0 keeps every cell.
    Returns:
        ``(position (B, 2) m, spread (B,) m, activity (B,))``.
    """
    check_tensor(activity, "activity", ndim=2, dims="(B, N)")
    check_tensor(moments, "moments", ndim=2, last=4, dims=f"({activity.shape[-1]}, 4)")
    if activity.shape[1] != moments.shape[0]:
        raise ValueError(f"activity has {activity.shape[1]} cells but there are {moments.shape[0]} centres")
    check_same_device(activity, "activity", moments, "centres")
    check_number(threshold, "threshold", low=0.0, high=1.0, high_open=True)
    return _place_code_readout(activity, moments, threshold)


def _place_code_readout(activity: Tensor, moments: Tensor, threshold: float) -> tuple[Tensor, Tensor, Tensor]:
    """:func:`place_code_readout` without its checks (the kernel a learning loop calls: it rates
    thousands of codes of one shape)."""
    a = _above_peak_fraction(activity, threshold)
    sums = a @ moments  # (B, 4): sum a c_x, sum a c_y, sum a |c|^2, sum a
    total = sums[:, 3:]
    mean = torch.where(total > 0, sums[:, :3] / total, moments[:, :3].mean(0, keepdim=True))
    position = mean[:, :2]
    spread = mean[:, 2].sub(position.square().sum(-1)).clamp_min_(0).sqrt_()
    return position, spread, _population_activity(activity)


def population_vector(activity: Tensor, centres: Tensor, *, threshold: float = 0.0) -> Tensor:
    """The position ``(B, 2)`` (m) a place code ``(B, N)`` stands for: :func:`place_code_readout`'s first output."""
    _check_code(activity, centres)
    return place_code_readout(activity, place_code_moments(centres), threshold=threshold)[0]


def place_code_spread(activity: Tensor, centres: Tensor, *, threshold: float = 0.0) -> tuple[Tensor, Tensor]:
    """``(sigma_pc (B,), centre_of_mass (B, 2))`` (m) of a place code ``(B, N)`` (:func:`place_code_readout`)."""
    _check_code(activity, centres)
    position, spread, _ = place_code_readout(activity, place_code_moments(centres), threshold=threshold)
    return spread, position


def population_activity(activity: Tensor) -> Tensor:
    """The mean rate of the population (``act_pc`` of eq. 6): ``(B, N)`` -> ``(B,)``."""
    check_tensor(activity, "activity", ndim=2, dims="(B, N)")
    return _population_activity(activity)


def _population_activity(activity: Tensor) -> Tensor:
    if activity.shape[1] == 0:
        return activity.new_zeros(activity.shape[0])
    return activity.mean(-1)
