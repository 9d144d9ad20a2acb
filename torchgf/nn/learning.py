"""Learning with a go-signal (Pugach et al. 2019, 2.2.4.1): "tactile input modulates the learning
rate as a Go signal, meaning that no tactile input induces no learning at all".

The rule is stochastic gradient descent on the go-weighted Euclidean error

.. math:: E = \\sum_b g_b \\, \\tfrac12 \\lVert Z_b - D_b \\rVert^2, \\qquad
          \\theta \\leftarrow \\theta - \\eta \\, \\partial E / \\partial \\theta,

so each sample's update is its own SGD step scaled by its go-signal :math:`g_b \\ge 0` (a batch
applies the sum of its samples' updates). Samples with :math:`g_b = 0` are removed before any
computation: a zero go-signal changes no weight, exactly, even when that sample's input or
target holds values that would otherwise overflow.

For a :class:`~torchgf.nn.GainField` in ``"full"`` or ``"sparse"`` mode the update is the
closed-form delta rule :math:`\\Delta W_{ij\\cdot} = -\\eta \\sum_b g_b X_{bi} Y_{bj} (Z_b - D_b)`,
written in place into the weight's storage (and, for ``"sparse"``, into the touched slices
only); other modes and other modules go through autograd. Both give the same update.
"""

from __future__ import annotations


import torch
from torch import Tensor, nn

import torchgf.functional.learning as F
from torchgf._checks import check_finite, check_floating, check_number, check_step_finite, check_tensor
from torchgf.functional.gain_field import outer_product
from torchgf.nn.gain_field import GainField


def _check_lr(lr: float) -> float:
    return check_number(lr, "lr", low=0.0, low_open=True)


def _check_loss(loss: Tensor, lr: float) -> None:
    """Refuse to apply an update computed from a non-finite error (the weights stay as they were)."""
    if not torch.compiler.is_compiling() and not bool(torch.isfinite(loss)):
        raise FloatingPointError(f"the go-weighted error is {loss.item()}: learning diverged or the inputs overflow; "
                                 f"the weights were left unchanged (lower lr={lr})")


def _check_target(z: Tensor, target: Tensor) -> None:
    if target.shape != z.shape:
        raise ValueError(f"target must have the layer's output shape {tuple(z.shape)}, got shape {tuple(target.shape)}")


def _select_go(layer: nn.Module, input1: Tensor, input2: Tensor, target: Tensor, go: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    check_tensor(input1, "input1", ndim=2, dims="(B, in1)")
    check_tensor(input2, "input2", ndim=2, dims="(B, in2)")
    check_tensor(target, "target", ndim=2, dims="(B, out)")
    check_tensor(go, "go", ndim=1, dims="(B,)")
    for name, t in (("input2", input2), ("target", target), ("go", go)):
        if t.device != input1.device:
            raise ValueError(f"{name} is on {t.device} but input1 is on {input1.device}; move them to one device")
    if go.dtype == torch.bool:
        go = go.to(input1.dtype if input1.is_floating_point() else torch.float32)
    check_floating(go, "go")
    check_floating(target, "target")
    param = next(layer.parameters(), None)
    if param is not None:
        for name, t in (("input1", input1), ("input2", input2), ("target", target)):
            if t.is_floating_point() and t.dtype != param.dtype:
                raise TypeError(f"{name} has dtype {t.dtype} but the layer's parameters have dtype {param.dtype}; cast one of them")
    b = input1.shape[0]
    for name, t in (("input2", input2), ("target", target)):
        if t.shape[0] != b:
            raise ValueError(f"{name} must have the batch size B={b} of input1, got shape {tuple(t.shape)}")
    if go.shape[0] != b:
        raise ValueError(f"go must have shape (B={b},), got shape {tuple(go.shape)}")
    check_finite(go, "go")
    if bool((go < 0).any()):
        raise ValueError(f"go must be >= 0 (a go-signal scales the learning rate), got min {go.min().item():g}")
    keep = (go > 0).nonzero(as_tuple=True)[0]
    return input1[keep], input2[keep], target[keep], go[keep]


def go_signal_sgd_step(layer: nn.Module, input1: Tensor, input2: Tensor, target: Tensor, go: Tensor, lr: float) -> Tensor:
    """One go-signal SGD step on ``layer`` (in place). Returns the go-weighted error E (a 0-dim tensor).

    Parameters with ``requires_grad=False`` are left as they are, on every path. The go-signals
    and the kept samples' targets are checked finite, and the error before any weight moves; a
    step that would leave a non-finite weight (an ``lr`` that overflows the update) is refused
    before any weight moves, with a ``FloatingPointError`` naming the rule and ``lr``.

    Args:
        layer: a :class:`~torchgf.nn.GainField`, or any Module ``layer(input1, input2) -> (B, out)``.
        input1: ``(B, in1)``; input2: ``(B, in2)``; target: ``(B, out)``, the desired output D,
            all of the layer's dtype.
        go: ``(B,)`` go-signals >= 0 (e.g. 1 for a touch event, 0 for none).
        lr: the learning rate eta, finite and > 0.
    """
    lr = _check_lr(lr)
    x, y, d, g = _select_go(layer, input1, input2, target, go)
    params = [p for p in layer.parameters()]
    if x.shape[0] == 0:
        return torch.zeros((), dtype=params[0].dtype if params else torch.float32, device=input1.device)
    check_finite(d, "target")
    if isinstance(layer, GainField) and layer.mode in ("full", "sparse"):
        return _delta_rule_step(layer, x, y, d, g, lr, sparse=(layer.mode == "sparse"))
    return _autograd_step(layer, x, y, d, g, lr)


def go_signal_delta(z: Tensor, d: Tensor, g: Tensor, lr: float) -> tuple[Tensor, Tensor]:
    """:func:`torchgf.functional.go_signal_delta` ``(E, dE/dZ)``, refused when ``E`` is not finite,
    before any weight moves (``lr`` names the learning rate in that message): what a rule that
    writes weights with the go-signal delta calls."""
    loss, delta = F.go_signal_delta(z, d, g)
    _check_loss(loss, lr)
    return loss, delta


@torch.no_grad()
def _delta_rule_step(layer: GainField, x: Tensor, y: Tensor, d: Tensor, g: Tensor, lr: float, *, sparse: bool) -> Tensor:
    z = layer(x, y)
    _check_target(z, d)
    loss, delta = go_signal_delta(z, d, g, lr)  # dE/dZ, (B', out)
    writes = []  # every write computed and checked before the first one is made
    if layer.weight_ijk.requires_grad:
        writes.append(_rows_update(layer.weight_rows(), x, y, delta, lr, sparse))
    if layer.bias is not None and layer.bias.requires_grad:
        step = lr * delta.sum(0)
        new_bias = layer.bias.sub(step)
        check_step_finite(new_bias, _RULE, lr)
        writes.append(lambda: layer.bias.copy_(new_bias))
    for write in writes:
        write()
    return loss


_RULE = "GoSignalSGD (the go-signal delta rule)"


def _rows_update(rows: Tensor, x: Tensor, y: Tensor, delta: Tensor, lr: float, sparse: bool):
    """The delta rule on the weight's rows ``(in1*in2, out)``, ``-lr p^T delta``, computed and
    checked finite; returns the write that applies it in place."""
    p = outer_product(x, y)  # (B', in1*in2)
    if not sparse:
        new = torch.addmm(rows, p.t(), delta, alpha=-lr)
        check_step_finite(new, _RULE, lr)
        return lambda: rows.copy_(new)
    touched = (p != 0).any(0).nonzero(as_tuple=True)[0]  # the slices read in the forward pass
    if not touched.numel():
        return lambda: None
    update = p[:, touched].t() @ delta
    # the touched rows as they will be (unique indices: one add each, the sum index_add_ would
    # make); checked, then copied in
    new = rows.index_select(0, touched).add_(update, alpha=-lr)
    check_step_finite(new, _RULE, lr)
    return lambda: rows.index_copy_(0, touched, new)


def _autograd_step(layer: nn.Module, x: Tensor, y: Tensor, d: Tensor, g: Tensor, lr: float) -> Tensor:
    params = [p for p in layer.parameters() if p.requires_grad]
    with torch.set_grad_enabled(bool(params)):
        z = layer(x, y)
        _check_target(z, d)
        loss, _ = go_signal_delta(z, d, g, lr)
        if not params:  # every parameter frozen: nothing to learn
            return loss
        grads = torch.autograd.grad(loss, params, allow_unused=True)
    with torch.no_grad():
        new = [None if grad is None else p.add(grad, alpha=-lr) for p, grad in zip(params, grads)]
        for value in new:
            if value is not None:
                check_step_finite(value, _RULE, lr)
        for p, value in zip(params, new):
            if value is not None:
                p.copy_(value)
    return loss.detach()


class GoSignalSGD(nn.Module):
    """The go-signal learning rule as an object: holds the learning rate, applied at update time.

    Args:
        lr: the learning rate eta, finite and > 0.

    Example:
        >>> from torchgf.nn import GainField
        >>> layer = GainField(100, 16, 64)
        >>> motor_code, touch, target_field = torch.rand(4, 100), torch.eye(16)[:4], torch.rand(4, 64)
        >>> rule = GoSignalSGD(lr=0.05)
        >>> error = rule.step(layer, motor_code, touch, target_field, go=touch.amax(1))
        >>> error.shape
        torch.Size([])
    """

    def __init__(self, lr: float = 0.1) -> None:
        super().__init__()
        self.lr = _check_lr(lr)

    def step(self, layer: nn.Module, input1: Tensor, input2: Tensor, target: Tensor, go: Tensor) -> Tensor:
        return go_signal_sgd_step(layer, input1, input2, target, go, self.lr)

    def extra_repr(self) -> str:
        return f"lr={self.lr}"
