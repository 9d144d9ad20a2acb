"""Hebbian learning of Strösslin et al. 2002: eq. (2), its reward-modulated form, and eq. (3).

Eq. (2):  ``dw_ij = eta * r_i * (r_j - w_ij)`` (postsynaptic ``r_i``, presynaptic ``r_j``); its
fixed point is ``w_ij = r_j``. Modulated by a reward ``q`` (the gating network, section 3.3):
``dw_ij = eta * q * r_i * (r_j - w_ij)``.

Eq. (3):  ``r_i = sum_j w_ij r_j / sum_j w_ij`` over the synapses of cell ``i``.
"""

from __future__ import annotations

from torch import Tensor

from torchgf._checks import check_tensor

__all__ = ["hebbian_update", "reward_modulated_hebbian_update", "synaptic_weighted_mean", "weighted_mean_rate"]


def hebbian_update(weight: Tensor, pre: Tensor, post: Tensor) -> Tensor:
    r"""Eq. (2) summed over a batch, without the learning rate: ``sum_b r_bi (r_bij - w_ij)``.

    The caller applies ``eta / B`` in its in-place update (``w.add_(dw, alpha=eta / B)``: one
    rounding, as every learning rule here does).

    Args:
        weight: ``(N, K)`` the weights ``w_ij`` of N cells with K synapses each.
        pre: ``(B, N, K)`` the presynaptic rate at every synapse, or ``(B, K)`` when all N cells
            read the same K inputs (then computed as one matrix product,
            ``post^T pre - (sum_b post) w``).
        post: ``(B, N)`` the postsynaptic rates (or the part of them a rule credits).
    Returns:
        ``(N, K)``.
    """
    _check_shapes(weight, pre, post)
    return _hebbian_update(weight, pre, post)


def _check_shapes(weight: Tensor, pre: Tensor, post: Tensor) -> None:
    check_tensor(weight, "weight", ndim=2, dims="(N, K)")
    check_tensor(post, "post", ndim=2, last=weight.shape[0], dims=f"(B, {weight.shape[0]})")
    check_tensor(pre, "pre", ndim=(2, 3), dims=f"(B, {weight.shape[1]}) or (B, {weight.shape[0]}, {weight.shape[1]})")
    if (pre.shape[0] != post.shape[0] or pre.shape[-1] != weight.shape[1]
            or (pre.ndim == 3 and pre.shape[1] != weight.shape[0])):
        raise ValueError(f"pre {tuple(pre.shape)}, post {tuple(post.shape)} and weight {tuple(weight.shape)} "
                         "do not fit")


def _hebbian_update(weight: Tensor, pre: Tensor, post: Tensor) -> Tensor:
    """:func:`hebbian_update` without its shape checks: the kernel torchgf's learning rules call
    once they have checked their own inputs (a learning loop applies it at every step)."""
    if pre.ndim == 2:
        return (post.T @ pre).sub_(post.sum(0)[:, None] * weight)
    return (post[..., None] * (pre - weight)).sum(0)


def _signed_hebbian_update(weight: Tensor, pre: Tensor, post: Tensor, decay: str) -> Tensor:
    """Eq. (2)'s summed step for signed postsynaptic terms ``c`` (``post``: a rate times a signed
    reward), ``(K, N)`` from ``(B, N)`` presynaptic rates and ``(B, K)`` terms, with one of three
    forms of the decay term: ``c^T pre - sum(c) w`` (``"modulated"``: eq. 2 times the reward, as
    written), ``c^T pre - sum(|c|) w`` (``"bounded"``) or ``c^T pre`` (``"none"``). The kernel,
    unchecked (:class:`~torchgf.nn.gating.GatingNetwork` checks ``decay``)."""
    if decay == "modulated":
        return _hebbian_update(weight, pre, post)
    if decay == "none":
        return post.T @ pre
    return (post.T @ pre).sub_(post.abs().sum(0)[:, None] * weight)


def reward_modulated_hebbian_update(weight: Tensor, pre: Tensor, post: Tensor, reward: Tensor) -> Tensor:
    r"""Eq. (2) times a reward per sample: :func:`hebbian_update` with ``post_bi * q_b``.

    A zero reward changes no weight; a negative one moves the weights away from the input.

    Args:
        weight, pre, post: as in :func:`hebbian_update`.
        reward: ``(B,)`` the rewards ``q_b``.
    Returns:
        ``(N, K)``.
    """
    check_tensor(reward, "reward", ndim=1, dims=f"({post.shape[0] if post.ndim else 'B'},)")
    return hebbian_update(weight, pre, post * reward[:, None])


def weighted_mean_rate(pre_rates: Tensor, index: Tensor, weight: Tensor) -> Tensor:
    r"""Eq. (3) for N cells with K synapses each, as one gather: ``(B, M) -> (B, N)``.

    Args:
        pre_rates: ``(B, M)`` the presynaptic population's rates.
        index: ``(N, K)`` long, the presynaptic cell of every synapse.
        weight: ``(N, K)`` non-negative weights (0 on unused slots); a cell whose weights sum to
            zero has rate 0.
    Returns:
        ``(B, N)``.
    """
    check_tensor(pre_rates, "pre_rates", ndim=2, dims="(B, M)")
    check_tensor(index, "index", ndim=2, dims="(N, K)")
    if weight.shape != index.shape:
        raise ValueError(f"weight must have the shape of index {tuple(index.shape)}, got {tuple(weight.shape)}")
    b, (n, k) = pre_rates.shape[0], index.shape
    if n == 0:
        return pre_rates.new_zeros(b, 0)
    return synaptic_weighted_mean(pre_rates.index_select(1, index.reshape(-1)).view(b, n, k), weight)


def synaptic_weighted_mean(pre: Tensor, weight: Tensor) -> Tensor:
    r"""Eq. (3) from the presynaptic rate at every synapse: ``(B, N, K), (N, K) -> (B, N)``.

    :func:`weighted_mean_rate` after its gather; a learning step that gathers the rates once for
    the rule (:func:`hebbian_update` takes the same ``(B, N, K)``) reads the rates from it too.

    Args:
        pre: ``(B, N, K)`` the presynaptic rate at each of the K synapses of each of N cells.
        weight: ``(N, K)`` non-negative weights (a cell whose weights sum to zero has rate 0).
    Returns:
        ``(B, N)``.
    """
    norm = weight / weight.sum(-1, keepdim=True).clamp_min(1e-12)
    return (pre * norm).sum(-1)
