"""Decoding a position from a population's activity by the nearest stored sample.

A nearest-neighbour decoder answers, for each query, the position of the stored sample whose
activity is closest (Minkowski ``p``-distance). Applied at every stage of a sensory pathway with the
same stored samples, it bounds what a read-out of that stage can recover: a stage whose
nearest-neighbour error is larger than its input's lost the position information in between.
"""

from __future__ import annotations

import torch
from torch import Tensor

from torchgf._checks import check_int, check_number, check_tensor

__all__ = ["nearest_neighbour_decode"]


def nearest_neighbour_decode(queries: Tensor, stored: Tensor, stored_positions: Tensor, *, p: float = 1.0,
                             chunk: int = 1024) -> Tensor:
    r"""The position of the nearest stored sample to each query.

    Args:
        queries: ``(B, D)`` the activities to decode.
        stored: ``(N, D)`` the stored samples' activities, ``N >= 1``.
        stored_positions: ``(N, P)`` their positions (for example ``P = 2``, m).
        p: the Minkowski exponent of the distance (1: the mean absolute difference of eq. (1) of
            Strösslin et al. 2002, up to the factor ``1/D``).
        chunk: queries per distance matrix (bounds the memory at ``chunk x N`` distances).
    Returns:
        ``(B, P)``: ``stored_positions[argmin_n |queries_b - stored_n|_p]``; ties go to the first
        stored sample.
    """
    check_tensor(queries, "queries", ndim=2, dims="(B, D)")
    check_tensor(stored, "stored", ndim=2, last=queries.shape[1], dims=f"(N, {queries.shape[1]})")
    check_tensor(stored_positions, "stored_positions", ndim=2, dims=f"({stored.shape[0]}, P)")
    if stored.shape[0] == 0:
        raise ValueError("stored must hold at least one sample, got shape (0, D)")
    if stored_positions.shape[0] != stored.shape[0]:
        raise ValueError(f"stored_positions must have one row per stored sample ({stored.shape[0]}), "
                         f"got shape {tuple(stored_positions.shape)}")
    check_number(p, "p", low=0.0, low_open=True)
    check_int(chunk, "chunk", low=1)
    dtype = torch.promote_types(queries.dtype, stored.dtype)
    if not dtype.is_floating_point:
        dtype = torch.get_default_dtype()
    stored = stored.to(dtype)
    index = torch.cat([torch.cdist(queries[i:i + chunk].to(dtype), stored, p=p).argmin(-1)
                       for i in range(0, queries.shape[0], chunk)]) if queries.shape[0] else \
        torch.zeros(0, dtype=torch.long, device=queries.device)
    return stored_positions[index]
