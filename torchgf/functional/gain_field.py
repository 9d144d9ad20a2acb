r"""The gain-field (sigma-pi) layer of Pugach et al. 2019, eq. (1):

.. math:: Z_k = \sum_i^{n_X} \sum_j^{n_Y} W_{ijk} X_i Y_j \; (+\, b_k)

``weight`` has torch.nn.Bilinear's layout ``(out, in1, in2)`` and may have any strides. Over
``(in1, in2, out)``-contiguous memory (how :class:`torchgf.nn.GainField` stores it),
``weight.permute(1, 2, 0).reshape(in1 * in2, out)`` (:func:`weight_rows`) is a free view, so that

- the dense path is one outer product and one GEMM, ``(B, in1*in2) @ (in1*in2, out)``
  (torch.bilinear loops over the output dimension and is about 8x slower on a CPU);
- each ``(i, j)`` slice ``W[:, i, j]`` is a contiguous row, which the sparse path gathers.

Every function takes batched ``(B, in1)``, ``(B, in2)`` inputs, or unbatched ``(in1,)``, ``(in2,)``
ones as nn.Bilinear does (output ``(out,)``). Only shapes, dtypes and devices are checked (no
host synchronisation): a NaN input gives a NaN output. In float32 a product ``x_i y_j`` beyond
about 3e38 (inputs beyond about 1e19) overflows to inf, and the output to inf or NaN; the values
are bounded where they enter (a population code in [0, 1], the skin's activations), and
:class:`torchgf.nn.GoSignalSGD` refuses an update computed from a non-finite error.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from torchgf._checks import check_floating, check_tensor

__all__ = [
    "gain_field",
    "gain_field_diagonal",
    "gain_field_factored",
    "gain_field_in_place_grad",
    "gain_field_sparse",
    "outer_product",
    "weight_rows",
]


def _check_inputs(x: Tensor, y: Tensor, in1: int, in2: int, out: int, weight: Tensor, bias: Tensor | None) -> bool:
    """Shapes, dtypes and devices of ``x``, ``y`` and ``bias`` against the weight; returns True
    for unbatched (1-D) inputs."""
    check_tensor(x, "x", ndim=(1, 2), dims=f"(B, in1={in1}) or (in1={in1},)")
    check_tensor(y, "y", ndim=(1, 2), dims=f"(B, in2={in2}) or (in2={in2},)")
    if x.ndim != y.ndim:
        raise ValueError(f"x and y must both be batched (2-D) or both unbatched (1-D), got x {tuple(x.shape)} and y {tuple(y.shape)}")
    if x.shape[-1] != in1:
        raise ValueError(f"x must have shape (B, in1={in1}), got shape {tuple(x.shape)}")
    if y.shape[-1] != in2:
        raise ValueError(f"y must have shape (B, in2={in2}), got shape {tuple(y.shape)}")
    if x.ndim == 2 and x.shape[0] != y.shape[0]:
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
    return x.ndim == 1


def _check_dense(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None) -> bool:
    if not isinstance(weight, Tensor) or weight.ndim != 3:
        raise ValueError(f"weight must have shape (out, in1, in2), got {getattr(weight, 'shape', type(weight).__name__)}")
    out, in1, in2 = weight.shape
    return _check_inputs(x, y, in1, in2, out, weight, bias)


def weight_rows(weight: Tensor) -> Tensor:
    """``weight (out, in1, in2)`` as rows ``(in1*in2, out)``, row ``i*in2 + j`` = ``W[:, i, j]``:
    a view for ``(in1, in2, out)``-contiguous storage, a copy otherwise."""
    out, in1, in2 = weight.shape
    return weight.permute(1, 2, 0).reshape(in1 * in2, out)


def outer_product(x: Tensor, y: Tensor) -> Tensor:
    """``(B, in1)``, ``(B, in2)`` -> ``(B, in1*in2)``, entry ``i*in2 + j`` = ``x_i y_j``."""
    return (x[:, :, None] * y[:, None, :]).reshape(x.shape[0], x.shape[1] * y.shape[1])


def gain_field(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None = None) -> Tensor:
    """The dense gain-field layer, eq. (1): the outer product ``x_i y_j`` then one GEMM.

    Args:
        x: ``(B, in1)`` or ``(in1,)``, e.g. a population-coded motor angle.
        y: ``(B, in2)`` or ``(in2,)``, e.g. the tactile vector.
        weight: ``(out, in1, in2)`` (torch.nn.Bilinear's layout).
        bias: ``(out,)`` or None.
    Returns:
        ``(B, out)`` or ``(out,)``.
    """
    if _check_dense(x, y, weight, bias):  # unbatched: a batch of one
        return gain_field(x[None], y[None], weight, bias)[0]
    p = outer_product(x, y)
    rows = weight_rows(weight)
    return p @ rows if bias is None else torch.addmm(bias, p, rows)


class _InPlaceWeightGrad(torch.autograd.Function):
    """``z = p @ W_rows (+ b)`` whose backward adds ``p^T g`` into ``W_ijk.grad`` in place when
    that gradient exists (and no graph of the gradient is being built)."""

    @staticmethod
    def forward(ctx, p: Tensor, weight_ijk: Tensor, bias: Tensor | None) -> Tensor:
        rows = weight_ijk.view(-1, weight_ijk.shape[-1])
        ctx.save_for_backward(p, weight_ijk)
        return p @ rows if bias is None else torch.addmm(bias, p, rows)

    @staticmethod
    def backward(ctx, g: Tensor):
        p, weight_ijk = ctx.saved_tensors
        rows = weight_ijk.view(-1, weight_ijk.shape[-1])
        grad_p = g.mm(rows.t()) if ctx.needs_input_grad[0] else None
        grad_w = None
        if ctx.needs_input_grad[1]:
            held = weight_ijk.grad
            if (held is not None and not torch.is_grad_enabled() and not held.requires_grad and held.is_contiguous()
                    and held.shape == weight_ijk.shape and held.dtype == g.dtype and held.device == g.device):
                held.view(-1, weight_ijk.shape[-1]).addmm_(p.t(), g)
            else:
                grad_w = p.t().mm(g).view(weight_ijk.shape)
        grad_b = g.sum(0) if ctx.needs_input_grad[2] else None
        return grad_p, grad_w, grad_b


def gain_field_in_place_grad(x: Tensor, y: Tensor, weight_ijk: Tensor, bias: Tensor | None = None) -> Tensor:
    """:func:`gain_field` (same output, same gradients) over the weight as ``W_ijk``
    ``(in1, in2, out)`` contiguous, whose backward writes the weight's gradient into the
    existing ``weight_ijk.grad`` in place (``addmm_``) instead of returning a new tensor.

    A training loop that keeps its gradients (``optimizer.zero_grad(set_to_none=False)``) thus
    allocates no new ``in1*in2*out`` gradient per step: measured at B=64, 100 x 16 -> 19200, the
    fresh 117 MiB gradient's page faults cost about as much as its GEMM. Where ``weight_ijk.grad``
    is None (the first step, or ``set_to_none=True``), or a graph of the gradient is being built
    (``create_graph=True``), the gradient is returned as usual. On the in-place path autograd sees
    no gradient for the weight: tensor hooks on it, post-accumulate-grad hooks and
    ``torch.autograd.grad`` with respect to it need ``weight_ijk.grad`` to be None.

    Args:
        x: ``(B, in1)`` or ``(in1,)``; y: ``(B, in2)`` or ``(in2,)``;
        weight_ijk: ``(in1, in2, out)``, contiguous (a leaf, e.g. ``GainField.weight_ijk``);
        bias: ``(out,)`` or None.
    Returns:
        ``(B, out)`` or ``(out,)``.
    """
    if not isinstance(weight_ijk, Tensor) or weight_ijk.ndim != 3 or not weight_ijk.is_contiguous():
        raise ValueError(f"weight_ijk must be a contiguous (in1, in2, out) tensor, got {getattr(weight_ijk, 'shape', type(weight_ijk).__name__)}")
    in1, in2, out = weight_ijk.shape
    if _check_inputs(x, y, in1, in2, out, weight_ijk, bias):
        return gain_field_in_place_grad(x[None], y[None], weight_ijk, bias)[0]
    return _InPlaceWeightGrad.apply(outer_product(x, y), weight_ijk, bias)


def _refuse_double_backward(grad: Tensor) -> Tensor:
    if torch.is_grad_enabled():
        raise RuntimeError("GainField mode='sparse' has no double backward (embedding_bag's backward is not differentiable): "
                           "use mode='full' to differentiate its gradients (create_graph=True)")
    return grad


def gain_field_sparse(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None = None) -> Tensor:
    """The gain-field layer reading only the slices ``W[:, i, j]`` whose product ``x_i y_j`` is
    non-zero: the case of the paper, a one-hot (or mostly zero) touch ``y`` and a population
    code ``x`` with few significant units. Same output as :func:`gain_field`.

    The non-zero products of each sample are summed with ``F.embedding_bag`` over the rows of
    ``weight``: it reads only those rows, a small part of the dense GEMM's bytes at the paper's
    sizes. The weight's gradient is exactly zero outside the slices read (a dense tensor:
    a sparse one cannot take the ``(out, in1, in2)`` layout whose rows are the slices).
    Gradients with respect to ``x`` and ``y`` are exact: when an input requires grad, the slices
    needed for its gradient (all ``i`` for every non-zero ``y_j``, all ``j`` for every non-zero
    ``x_i``) are read too. A double backward (``create_graph=True``) is refused by name.

    Zeros are exact zeros: a population code is sparse here only where it was truncated (e.g.
    at 3 sigma). Counting the non-zeros synchronises with the host; under ``torch.compile``
    (where that count would break the graph) the dense product runs instead, with the same values.

    Args:
        x: ``(B, in1)`` or ``(in1,)``; y: ``(B, in2)`` or ``(in2,)``; weight: ``(out, in1, in2)``;
        bias: ``(out,)`` or None.
    Returns:
        ``(B, out)`` or ``(out,)``.
    """
    if _check_dense(x, y, weight, bias):
        return gain_field_sparse(x[None], y[None], weight, bias)[0]
    if torch.compiler.is_compiling():
        return gain_field(x, y, weight, bias)
    b, in1, in2 = x.shape[0], x.shape[1], y.shape[1]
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
    z = F.embedding_bag(row, weight_rows(weight), offsets, mode="sum", per_sample_weights=values)
    if bias is not None:
        z = z + bias
    if z.requires_grad:
        z.register_hook(_refuse_double_backward)
    return z


def gain_field_factored(x: Tensor, y: Tensor, factor_in1: Tensor, factor_in2: Tensor, factor_out: Tensor,
                        bias: Tensor | None = None) -> Tensor:
    """The factored gain field (Memisevic 2011): ``W_ijk = sum_f U_if V_jf O_kf``, so
    ``Z = ((x U) * (y V)) O^T``: three thin GEMMs instead of one of in1*in2*out.

    Args:
        x: ``(B, in1)`` or ``(in1,)``; y: ``(B, in2)`` or ``(in2,)``;
        factor_in1: U ``(in1, F)``; factor_in2: V ``(in2, F)``; factor_out: O ``(out, F)``;
        bias: ``(out,)`` or None.
    Returns:
        ``(B, out)`` or ``(out,)``.
    """
    for name, t in (("factor_in1", factor_in1), ("factor_in2", factor_in2), ("factor_out", factor_out)):
        check_tensor(t, name, ndim=2, dims="(size, F)")
    in1, rank = factor_in1.shape
    if factor_in2.shape[1] != rank or factor_out.shape[1] != rank:
        raise ValueError(f"factors must share their rank F: U {tuple(factor_in1.shape)}, V {tuple(factor_in2.shape)}, O {tuple(factor_out.shape)}")
    if _check_inputs(x, y, in1, factor_in2.shape[0], factor_out.shape[0], factor_in1, bias):
        return gain_field_factored(x[None], y[None], factor_in1, factor_in2, factor_out, bias)[0]
    h = (x @ factor_in1) * (y @ factor_in2)
    return h @ factor_out.t() if bias is None else torch.addmm(bias, h, factor_out.t())


def gain_field_diagonal(x: Tensor, y: Tensor, weight: Tensor, bias: Tensor | None = None) -> Tensor:
    """The term-by-term gain field the paper mentions (and does not use): ``Z_k = sum_i W_ki x_i y_i``.

    Args:
        x, y: ``(B, n)`` or ``(n,)`` with the same n; weight: ``(out, n)``; bias: ``(out,)`` or None.
    Returns:
        ``(B, out)`` or ``(out,)``.
    """
    check_tensor(weight, "weight", ndim=2, dims="(out, n)")
    out, n = weight.shape
    _check_inputs(x, y, n, n, out, weight, bias)
    return F.linear(x * y, weight, bias)  # (F.linear takes unbatched inputs as they are)
