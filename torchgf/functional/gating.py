"""The gating network's signals (Strösslin et al. 2002, section 3.3): its five inputs, the
place-code reward of eq. (6), and a path-integration agreement signal (beyond the paper).

Eq. (6): ``q = [exp(-(sigma_pc - sigma_opt)^2 / (2 sigma_size^2)) - d_size]
* [exp(-(act_pc - act_opt)^2 / (2 sigma_act^2)) - d_act]``. As written in the paper, the product
is positive also when both brackets are negative (a very disperse code at a very wrong activity);
:func:`gating_reward` computes it as written.
"""

from __future__ import annotations

import math
from typing import Optional

import torch
from torch import Tensor

from torchgf._checks import check_floating, check_number, check_same_device, check_tensor
from torchgf.functional.place_cells import place_code_spread, population_activity

__all__ = ["GATING_INPUTS", "calibrated_reward_constants", "gating_inputs", "gating_reward",
           "path_integration_agreement"]

#: The gating network's five inputs, in order.
GATING_INPUTS = ("mUV", "mUT", "mMM", "rV", "rT")


def gating_reward(spread: Tensor, activity: Tensor, *, sigma_opt: float, sigma_size: float, d_size: float,
                  act_opt: float, sigma_act: float, d_act: float) -> Tensor:
    r"""Eq. (6): the reward of a place code from its spread ``sigma_pc`` and activity ``act_pc``.

    Args:
        spread: ``(B,)`` the spread of the place code around its centre of mass (m).
        activity: ``(B,)`` its mean activity.
        sigma_opt, sigma_size: the optimal spread and the tolerance around it (m; checked > 0 where
            they are set, :class:`~torchgf.nn.gating.PlaceCodeReward`).
        d_size: the offset below which the spread bracket turns negative.
        act_opt, sigma_act: the optimal activity and the tolerance around it (> 0 for sigma_act).
        d_act: the offset of the activity bracket.
    Returns:
        ``(B,)`` rewards ``q``.
    """
    check_tensor(spread, "spread", ndim=1, dims="(B,)")
    check_tensor(activity, "activity", ndim=1, dims="(B,)")
    if spread.shape != activity.shape:
        raise ValueError(f"spread {tuple(spread.shape)} and activity {tuple(activity.shape)} must have one shape")
    check_floating(spread, "spread")
    check_floating(activity, "activity")
    check_same_device(spread, "spread", activity, "activity")
    for name, value in (("sigma_opt", sigma_opt), ("sigma_size", sigma_size), ("d_size", d_size), ("act_opt", act_opt),
                        ("sigma_act", sigma_act), ("d_act", d_act)):
        check_number(value, name)
    return _gating_reward(spread, activity, sigma_opt, sigma_size, d_size, act_opt, sigma_act, d_act)


def _gating_reward(spread: Tensor, activity: Tensor, sigma_opt: float, sigma_size: float, d_size: float,
                   act_opt: float, sigma_act: float, d_act: float) -> Tensor:
    """:func:`gating_reward` without its checks (the kernel a learning loop calls)."""
    size = (spread - sigma_opt).square_().mul_(-0.5 / sigma_size**2).exp_().sub_(d_size)
    act = (activity - act_opt).square_().mul_(-0.5 / sigma_act**2).exp_().sub_(d_act)
    return size.mul_(act)


def calibrated_reward_constants(idiothetic_rates: Tensor, idiothetic_centres: Tensor, place_centres: Tensor, *,
                                d_act: float, threshold: float = 0.0, sigma_opt: Optional[float] = None,
                                sigma_size: Optional[float] = None, d_size: Optional[float] = None,
                                act_opt: Optional[float] = None, sigma_act: Optional[float] = None) -> dict:
    """The constants of eq. (6) calibrated against the idiothetic (path-integration) code; a
    constant given here wins.

    ``sigma_opt`` and ``act_opt`` are the mean spread and mean activity of the idiothetic code;
    ``sigma_size`` is half the distance from ``sigma_opt`` to the spread of a uniform code over all
    place cells (at least 1 mm) and ``d_size`` makes the spread bracket vanish for that uniform
    code; ``sigma_act = act_opt / 2``.

    Args:
        idiothetic_rates: ``(T, N_id)`` the idiothetic code at T odometry positions.
        idiothetic_centres: ``(N_id, 2)`` its field centres (m).
        place_centres: ``(N, 2)`` the allothetic place cells' field centres (m).
        d_act: the activity bracket's offset (not calibrated: passed through;
            :class:`~torchgf.nn.gating.PlaceCodeReward` holds its default).
        threshold: the read-out's fraction of the peak (:func:`~torchgf.functional.place_cells.place_code_readout`).
    Returns:
        ``{"sigma_opt", "sigma_size", "d_size", "act_opt", "sigma_act", "d_act", "uniform_spread"}``.
    """
    if sigma_opt is None:
        sigma_opt = float(place_code_spread(idiothetic_rates, idiothetic_centres, threshold=threshold)[0].mean())
    if act_opt is None:
        act_opt = float(population_activity(idiothetic_rates).mean())
    uniform = float(place_code_spread(place_centres.new_ones(1, place_centres.shape[0]), place_centres)[0][0])
    if sigma_size is None:
        sigma_size = max((uniform - sigma_opt) / 2, 1e-3)
    if d_size is None:
        d_size = math.exp(-((uniform - sigma_opt) ** 2) / (2 * sigma_size**2))
    if sigma_act is None:
        sigma_act = max(act_opt / 2, 1e-6)
    return {"sigma_opt": sigma_opt, "sigma_size": sigma_size, "d_size": d_size, "act_opt": act_opt,
            "sigma_act": sigma_act, "d_act": d_act, "uniform_spread": uniform}


def gating_inputs(unimodal_visual: Tensor, unimodal_tactile: Tensor, multimodal: Tensor, brightness: Tensor,
                  proximity: Tensor) -> Tensor:
    """Stack the five inputs of the gating network, ``(B, 5)`` in the order of :data:`GATING_INPUTS`.

    Args:
        unimodal_visual, unimodal_tactile, multimodal: ``(B, N_pop)`` SC rates (their means are
            mUV, mUT, mMM; 0 for an empty population).
        brightness: ``(B,)`` the mean pixel brightness of the raw image, rV, in ``[0, 1]``.
        proximity: ``(B, 8)`` the scaled proximity values (their mean is rT).
    """
    for name, rates in (("unimodal_visual", unimodal_visual), ("unimodal_tactile", unimodal_tactile),
                        ("multimodal", multimodal)):
        check_tensor(rates, name, ndim=2, dims="(B, N)")
    check_tensor(brightness, "brightness", ndim=1, dims="(B,)")
    check_tensor(proximity, "proximity", ndim=2, dims="(B, 8)")
    b = proximity.shape[0]
    cols = [r.mean(-1, keepdim=True) if r.shape[-1] else proximity.new_zeros(b, 1)
            for r in (unimodal_visual, unimodal_tactile, multimodal)]
    cols += [brightness[:, None].to(proximity.dtype), proximity.mean(-1, keepdim=True)]
    return torch.cat(cols, dim=-1)


def path_integration_agreement(allothetic_position: Tensor, idiothetic_position: Tensor, scale: float) -> Tensor:
    r"""A place-code quality beyond the paper: how well the allothetic code agrees with the
    idiothetic (path-integration) code, ``q = -|x_allo - x_idio| / scale``.

    ``x_allo`` and ``x_idio`` are the population vectors of the two codes (m); ``scale`` is the
    place-field width, so ``q`` is the disagreement in field widths, 0 when they agree: it rates
    accuracy against the calibration signal the robot carries (Arleo & Gerstner 2000) where eq. (6)
    rates only compactness and activity.

    Args:
        allothetic_position: ``(B, 2)`` the allothetic code's population vector (m).
        idiothetic_position: ``(B, 2)`` the idiothetic code's population vector (m).
        scale: the place-field width (m, > 0).
    Returns:
        ``(B,)``, ``<= 0``.
    """
    check_tensor(allothetic_position, "allothetic_position", ndim=2, last=2, dims="(B, 2)")
    check_tensor(idiothetic_position, "idiothetic_position", ndim=2, last=2, dims="(B, 2)")
    check_number(scale, "scale", low=0.0, low_open=True)
    return _path_integration_agreement(allothetic_position, idiothetic_position, scale)


def _path_integration_agreement(allothetic_position: Tensor, idiothetic_position: Tensor, scale: float) -> Tensor:
    """:func:`path_integration_agreement` without its checks (the kernel a learning loop calls)."""
    return (allothetic_position - idiothetic_position).norm(dim=-1).div_(-scale)
