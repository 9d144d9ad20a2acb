r"""The go-signal delta rule of Pugach et al. 2019, 2.2.4.1, as a pure function: the go-weighted
Euclidean error and its gradient with respect to the outputs,

.. math:: E = \sum_b g_b \, \tfrac12 \lVert Z_b - D_b \rVert^2, \qquad
          \partial E / \partial Z_b = g_b (Z_b - D_b),

the factor every delta-rule update multiplies by its inputs (:class:`torchgf.nn.GoSignalSGD`,
:class:`torchgf.models.MultiJointBodySchema`). No value is checked here; the learning rules that
write weights refuse a non-finite ``E`` before any weight moves.
"""

from __future__ import annotations

from torch import Tensor

__all__ = ["go_signal_delta"]


def go_signal_delta(z: Tensor, d: Tensor, g: Tensor) -> tuple[Tensor, Tensor]:
    """``(E, dE/dZ)`` for outputs ``z`` and targets ``d`` ``(B, out)`` with go-signals ``g`` ``(B,)``:
    ``E`` a 0-dim tensor (differentiable), ``dE/dZ`` ``(B, out)``."""
    err = z - d
    return 0.5 * (g * err.pow(2).sum(1)).sum(), g[:, None] * err
