"""The superior colliculus of Strösslin et al. 2002, section 3.2: the multimodal rate, eq. (4),
``r_i = tanh(k * UV_i * UT_i)``: both modalities must be active."""

from __future__ import annotations

from torch import Tensor

from torchgf._checks import check_number, check_tensor

__all__ = ["multimodal_rate"]


def multimodal_rate(visual_term: Tensor, tactile_term: Tensor, k: float) -> Tensor:
    r"""Eq. (4): ``tanh(k * visual_term * tactile_term)``.

    Args:
        visual_term: ``(B, N)`` the weighted mean (eq. 3) of each MM cell's UV inputs.
        tactile_term: ``(B, N)`` the weighted mean of its UT inputs.
        k: the gain constant (> 0).
    """
    check_tensor(visual_term, "visual_term", ndim=2, dims="(B, N)")
    check_tensor(tactile_term, "tactile_term", ndim=2, dims="(B, N)")
    if visual_term.shape != tactile_term.shape:
        raise ValueError(f"visual_term {tuple(visual_term.shape)} and tactile_term {tuple(tactile_term.shape)} "
                         "must have the same shape")
    check_number(k, "k", low=0.0, low_open=True)
    return (visual_term * tactile_term).mul_(k).tanh_()
