r"""The gain-field (sigma-pi) layer of Pugach et al. 2019, eq. (1):

.. math:: Z_k = \sum_i^{n_X} \sum_j^{n_Y} W_{ijk} X_i Y_j \; (+\, b_k)

``weight`` has torch.nn.Bilinear's layout ``(out, in1, in2)``. Any strides are accepted; the
layer stores it over ``(in1, in2, out)``-contiguous memory (see :class:`torchgf.nn.GainField`),
for which ``weight.permute(1, 2, 0).reshape(in1 * in2, out)`` is a free view, so that

- the dense path is one outer product and one GEMM, ``(B, in1*in2) @ (in1*in2, out)``
  (torch.bilinear loops over the output dimension and is about 8x slower on a CPU);
- each ``(i, j)`` slice ``W[:, i, j]`` is a contiguous row, which the sparse path gathers.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from torchgf.functional._checks import check_finite, check_floating, check_tensor


def _check_inputs(x: Tensor, y: Tensor, in1: int, in2: int, out: int, weight: Tensor, bias: Tensor | None) -> None:
    check_tensor(x, "x", ndim=2, dims=f"(B, in1={in1})")
    check_tensor(y, "y", ndim=2, dims=f"(B, in2={in2})")
    if x.shape[1] != in1:
        raise ValueError(f"x must have shape (B, in1={in1}), got shape {tuple(x.shape)}")
    if y.shape[1] != in2:
        raise ValueError(f"y must have shape (B, in2={in2}), got shape {tuple(y.shape)}")
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"x and y must have the same batch size B, got x {tuple(x.shape)} and y {tuple(y.shape)}")
    check_floating(x, "x")
    check_floating(y, "y")
    for name, t in (("x", x), ("y", y)):
        if t.device != weight.device:
            raise ValueError(f"{name} is on {t.device} but the layer's weight is on {weight.device}; move one of them")
        if t.dtype != weight.dtype:
            raise TypeError(f"{name} has dtype {t.dtype} but the layer's weight has dtype {weight.dtype}; cast one of them")
    if bias is not None and tuple(bias.shape) != (out,):
        raise ValueError(f"bias must have shape (out={out},), got shape {tuple(bias.shape)}")
    check_finite(x, "x")
    check_finite(y, "y")


def _check_dense(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None) -> tuple[int, int, int]:
    if not isinstance(weight, Tensor) or weight.ndim != 3:
        raise ValueError(f"weight must have shape (out, in1, in2), got {getattr(weight, 'shape', type(weight).__name__)}")
    out, in1, in2 = weight.shape
    _check_inputs(x, y, in1, in2, out, weight, bias)
    return out, in1, in2


def _weight_rows(weight: Tensor) -> Tensor:
    """``weight (out, in1, in2)`` as rows ``(in1*in2, out)``; a view for (in1, in2, out) storage."""
    out, in1, in2 = weight.shape
    return weight.permute(1, 2, 0).reshape(in1 * in2, out)


def outer_product(x: Tensor, y: Tensor) -> Tensor:
    """``(B, in1)``, ``(B, in2)`` -> ``(B, in1*in2)``, entry ``i*in2 + j`` = ``x_i y_j``."""
    return (x[:, :, None] * y[:, None, :]).reshape(x.shape[0], x.shape[1] * y.shape[1])


def gain_field(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None = None) -> Tensor:
    """The dense gain-field layer, eq. (1): the outer product ``x_i y_j`` then one GEMM.

    Args:
        x: ``(B, in1)``, e.g. a population-coded motor angle.
        y: ``(B, in2)``, e.g. the tactile vector.
        weight: ``(out, in1, in2)`` (torch.nn.Bilinear's layout).
        bias: ``(out,)`` or None.
    Returns:
        ``(B, out)``.
    """
    out, in1, in2 = _check_dense(x, y, weight, bias)
    rows = _weight_rows(weight)
    p = outer_product(x, y)
    if bias is None:
        return p @ rows
    return torch.addmm(bias, p, rows)


def gain_field_sparse(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None = None) -> Tensor:
    """The gain-field layer reading only the slices ``W[:, i, j]`` whose product ``x_i y_j`` is
    non-zero: the case of the paper, a one-hot (or mostly zero) touch ``y`` and a population
    code ``x`` with few significant units. Same output as :func:`gain_field`.

    The non-zero products of each sample are summed with ``F.embedding_bag`` over the rows of
    ``weight``. The weight's gradient is exactly zero outside the slices read (a dense tensor:
    a sparse one cannot take the ``(out, in1, in2)`` layout whose rows are the slices). Gradients with respect to ``x`` and ``y`` are exact: when an
    input requires grad, the slices needed for its gradient (all ``i`` for every non-zero
    ``y_j``, all ``j`` for every non-zero ``x_i``) are read too.

    Zeros are exact zeros: a population code is sparse here only where it was truncated (e.g.
    at 3 sigma). This path synchronises with the host to count the non-zeros (a graph break
    under torch.compile).

    Args:
        x: ``(B, in1)``; y: ``(B, in2)``; weight: ``(out, in1, in2)``; bias: ``(out,)`` or None.
    Returns:
        ``(B, out)``.
    """
    out, in1, in2 = _check_dense(x, y, weight, bias)
    b = x.shape[0]
    p = x[:, :, None] * y[:, None, :]  # (B, in1, in2)
    read = p != 0
    if x.requires_grad and torch.is_grad_enabled():
        read = read | (y != 0)[:, None, :]
    if y.requires_grad and torch.is_grad_enabled():
        read = read | (x != 0)[:, :, None]
    read = read.reshape(b, in1 * in2)
    sample, row = read.nonzero(as_tuple=True)  # sorted by sample
    counts = torch.bincount(sample, minlength=b)
    offsets = torch.zeros(b, dtype=torch.long, device=x.device)
    if b > 1:
        offsets[1:] = counts.cumsum(0)[:-1]
    values = p.reshape(b, in1 * in2)[sample, row]
    rows = _weight_rows(weight)
    z = F.embedding_bag(row, rows, offsets, mode="sum", per_sample_weights=values)
    if bias is not None:
        z = z + bias
    return z


def gain_field_factored(x: Tensor, y: Tensor, factor_in1: Tensor, factor_in2: Tensor, factor_out: Tensor, bias: Tensor | None = None) -> Tensor:
    """The factored gain field (Memisevic 2011): ``W_ijk = sum_f U_if V_jf O_kf``, so
    ``Z = ((x U) * (y V)) O^T``: three thin GEMMs instead of one of in1*in2*out.

    Args:
        x: ``(B, in1)``; y: ``(B, in2)``;
        factor_in1: U ``(in1, F)``; factor_in2: V ``(in2, F)``; factor_out: O ``(out, F)``.
    Returns:
        ``(B, out)``.
    """
    in1, rank = factor_in1.shape
    in2 = factor_in2.shape[0]
    out = factor_out.shape[0]
    if factor_in2.shape[1] != rank or factor_out.shape[1] != rank:
        raise ValueError(f"factors must share their rank F: U {tuple(factor_in1.shape)}, V {tuple(factor_in2.shape)}, O {tuple(factor_out.shape)}")
    _check_inputs(x, y, in1, in2, out, factor_in1, bias)
    h = (x @ factor_in1) * (y @ factor_in2)
    if bias is None:
        return h @ factor_out.t()
    return torch.addmm(bias, h, factor_out.t())


def gain_field_diagonal(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None = None) -> Tensor:
    """The term-by-term gain field the paper mentions (and does not use): ``Z_k = sum_i W_ki x_i y_i``.

    Args:
        x, y: ``(B, n)`` with the same n; weight: ``(out, n)``.
    Returns:
        ``(B, out)``.
    """
    out, n = weight.shape
    _check_inputs(x, y, n, n, out, weight, bias)
    return F.linear(x * y, weight, bias)
