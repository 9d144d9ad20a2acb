"""The gating network of Strösslin et al. 2002, section 3.3 and Fig. 2b.

Five input neurons (mUV, mUT, mMM: the mean unimodal-visual, unimodal-tactile and multimodal SC
activity; rV: the mean pixel brightness of the raw camera image; rT: the mean proximity input)
are fully connected to two output neurons whose rates are the gate values ``g_VC`` and ``g_TC`` of
eq. (5). The weights learn by eq. (2) modulated by a reward ``q`` (eq. 6) that rates the allothetic
place code: compact activity (spread ``sigma_pc`` around its centre of mass near ``sigma_opt``) at
a reasonable population activity (``act_pc`` near ``act_opt``):

    q = [exp(-(sigma_pc - sigma_opt)^2 / (2 sigma_size^2)) - d_size]
        * [exp(-(act_pc - act_opt)^2 / (2 sigma_act^2)) - d_act]

Note that, as written in the paper, the product is positive also when both brackets are negative
(a very disperse code at a very wrong activity); :func:`gating_reward` computes it as written.

Learning needs exploration: the robot acts with gates ``g + xi`` (``xi`` Gaussian, clipped at 0),
and the reward of that place code drives the update ``dw_ij = eta * q * r_i * (r_j - w_ij)``
(:func:`torchgf.nn.hebbian.reward_modulated_hebbian_update`). Which postsynaptic rate ``r_i`` the
rule credits is the ``post`` option: ``"rate"``, the emitted gate as in eq. (2), or
``"fluctuation"``, its exploratory part ``xi_i`` (the node-perturbation reading of a three-factor
Hebbian rule, which follows the gradient of the expected reward). With ``baseline_rate > 0`` the
reward is taken relative to its running mean; a caller that can rate the noise-free gates' place
code for the same input passes that reward as ``baseline`` instead (the reward difference the
exploration made).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from torchgf.functional._checks import check_finite, check_floating, check_tensor

__all__ = ["GATING_INPUTS", "GatingNetwork", "PlaceCodeReward", "gating_inputs", "gating_reward"]

#: The gating network's five inputs, in order.
GATING_INPUTS = ("mUV", "mUT", "mMM", "rV", "rT")


def gating_reward(spread: Tensor, activity: Tensor, *, sigma_opt: float, sigma_size: float, d_size: float,
                  act_opt: float, sigma_act: float, d_act: float) -> Tensor:
    r"""Eq. (6): the reward of a place code from its spread ``sigma_pc`` and activity ``act_pc``.

    Args:
        spread: ``(B,)`` the spread of the place code around its centre of mass (m).
        activity: ``(B,)`` its mean activity.
        sigma_opt, sigma_size: the optimal spread and the tolerance around it (m, > 0 for sigma_size).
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
    if not sigma_size > 0 or not sigma_act > 0:
        raise ValueError(f"sigma_size and sigma_act must be > 0, got {sigma_size} and {sigma_act}")
    size = (spread - sigma_opt).square_().mul_(-0.5 / sigma_size**2).exp_().sub_(d_size)
    act = (activity - act_opt).square_().mul_(-0.5 / sigma_act**2).exp_().sub_(d_act)
    return size.mul_(act)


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


class PlaceCodeReward(nn.Module):
    r"""Eq. (6) with its six constants: ``forward(spread, activity) -> q``.

    Args:
        sigma_opt, sigma_size, d_size, act_opt, sigma_act, d_act: see :func:`gating_reward`.

    Shape:
        - forward: ``(B,)``, ``(B,)`` -> ``(B,)``.
    """

    def __init__(self, sigma_opt: float = 0.085, sigma_size: float = 0.085, d_size: float = 0.5,
                 act_opt: float = 0.04, sigma_act: float = 0.04, d_act: float = 0.5) -> None:
        super().__init__()
        if not sigma_size > 0 or not sigma_act > 0:
            raise ValueError(f"sigma_size and sigma_act must be > 0, got {sigma_size} and {sigma_act}")
        self.sigma_opt = float(sigma_opt)
        self.sigma_size = float(sigma_size)
        self.d_size = float(d_size)
        self.act_opt = float(act_opt)
        self.sigma_act = float(sigma_act)
        self.d_act = float(d_act)

    def forward(self, spread: Tensor, activity: Tensor) -> Tensor:
        return gating_reward(spread, activity, sigma_opt=self.sigma_opt, sigma_size=self.sigma_size,
                             d_size=self.d_size, act_opt=self.act_opt, sigma_act=self.sigma_act, d_act=self.d_act)

    def extra_repr(self) -> str:
        return (f"sigma_opt={self.sigma_opt:g}, sigma_size={self.sigma_size:g}, d_size={self.d_size:g}, "
                f"act_opt={self.act_opt:g}, sigma_act={self.sigma_act:g}, d_act={self.d_act:g}")


class GatingNetwork(nn.Module):
    r"""Five inputs fully connected to two gates, trained by reward-modulated Hebbian learning.

    The gates are ``g = clamp(gain * W x, 0, max_gate)``: linear output neurons with gain ``gain``.
    (The Hebbian fixed point ``w_ij -> r_j`` keeps the weights on the scale of the inputs; the gain
    sets the scale of the gates.)

    Args:
        n_inputs: 5 (mUV, mUT, mMM, rV, rT).
        n_outputs: 2 (g_VC, g_TC).
        initial_weight: every weight's value after :meth:`reset_state` (equal gates at the start).
        gain: the output neurons' gain.
        lr: the learning rate ``eta``.
        exploration_std: the spread of the exploratory noise added to the gates while learning.
        max_gate: the largest gate value.
        post: which postsynaptic rate the rule credits, ``"rate"`` (the emitted gate, eq. 2) or
            ``"fluctuation"`` (its exploratory part).
        baseline_rate: the rate of the running mean of the reward that is subtracted from it
            (0: the raw reward of eq. 6).
        min_weight, max_weight: the weights are clipped into this range after each update.

    Shape:
        - forward: ``(B, 5)`` -> ``(B, 2)``.

    Attributes:
        weight: buffer ``(2, 5)``, the synaptic weights (row 0 onto g_VC, row 1 onto g_TC).
        reward_baseline: buffer ``()``, the running mean of the reward.
        n_updates: buffer ``()`` long, the number of learning steps taken.

    Examples:
        >>> net = GatingNetwork()
        >>> net(torch.tensor([[0.1, 0.0, 0.0, 0.5, 0.0]]))
        tensor([[0.3000, 0.3000]])
    """

    def __init__(self, n_inputs: int = 5, n_outputs: int = 2, *, initial_weight: float = 0.5, gain: float = 1.0,
                 lr: float = 0.05, exploration_std: float = 0.1, max_gate: float = 2.0, post: str = "rate",
                 baseline_rate: float = 0.0, min_weight: float = -5.0, max_weight: float = 5.0,
                 device=None, dtype=None) -> None:
        super().__init__()
        if n_inputs < 1 or n_outputs < 1:
            raise ValueError(f"n_inputs and n_outputs must be >= 1, got {n_inputs} and {n_outputs}")
        if lr < 0 or exploration_std < 0 or not max_gate > 0 or not gain > 0:
            raise ValueError(f"need lr >= 0, exploration_std >= 0, max_gate > 0 and gain > 0; got {lr}, "
                             f"{exploration_std}, {max_gate}, {gain}")
        if post not in ("rate", "fluctuation"):
            raise ValueError(f"post must be 'rate' or 'fluctuation', got {post!r}")
        if not 0 <= baseline_rate <= 1:
            raise ValueError(f"baseline_rate must lie in [0, 1], got {baseline_rate}")
        if not min_weight < max_weight:
            raise ValueError(f"min_weight must be < max_weight, got {min_weight} and {max_weight}")
        self.n_inputs = int(n_inputs)
        self.n_outputs = int(n_outputs)
        self.initial_weight = float(initial_weight)
        self.gain = float(gain)
        self.lr = float(lr)
        self.exploration_std = float(exploration_std)
        self.max_gate = float(max_gate)
        self.post = post
        self.baseline_rate = float(baseline_rate)
        self.min_weight = float(min_weight)
        self.max_weight = float(max_weight)
        self.register_buffer("weight", torch.empty(n_outputs, n_inputs, device=device, dtype=dtype))
        self.register_buffer("reward_baseline", torch.zeros((), device=device, dtype=dtype))
        self.register_buffer("n_updates", torch.zeros((), dtype=torch.long, device=device))
        self.reset_state()

    def reset_state(self) -> None:
        """All weights to ``initial_weight``, the reward baseline to 0."""
        with torch.no_grad():
            self.weight.fill_(self.initial_weight)
            self.reward_baseline.zero_()
            self.n_updates.zero_()

    def forward(self, inputs: Tensor) -> Tensor:
        check_tensor(inputs, "inputs", ndim=2, last=self.n_inputs, dims=f"(B, {self.n_inputs})")
        if inputs.device != self.weight.device:
            raise ValueError(f"inputs is on {inputs.device} but the gating network is on {self.weight.device}")
        check_floating(inputs, "inputs")
        return (inputs.to(self.weight.dtype) @ self.weight.T).mul_(self.gain).clamp_(0.0, self.max_gate)

    def explore(self, gates: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """The gates with exploratory Gaussian noise (std ``exploration_std``), clipped to ``[0, max_gate]``."""
        noise = torch.randn(gates.shape, generator=generator, device=gates.device, dtype=gates.dtype)
        return (gates + self.exploration_std * noise).clamp(0.0, self.max_gate)

    @torch.no_grad()
    def learn_(self, inputs: Tensor, emitted: Tensor, reward: Tensor | float, gates: Tensor | None = None,
               baseline: Tensor | None = None) -> Tensor:
        """One reward-modulated Hebbian step (eq. 2 times ``q``), averaged over the batch.

        Args:
            inputs: ``(B, 5)`` the presynaptic rates.
            emitted: ``(B, 2)`` the gates the place code used (with exploration).
            reward: ``(B,)`` or a scalar, the reward ``q`` of eq. (6) for that place code.
            gates: ``(B, 2)`` the noise-free gates (needed for ``post="fluctuation"``; default
                ``self(inputs)``).
            baseline: ``(B,)`` the reward the noise-free gates earn for the same input (the
                place code without exploration); given, it is subtracted instead of the running
                mean (which then does not change).
        Returns:
            ``(B,)`` the reward after the baseline was subtracted (what modulated the update).
        """
        check_tensor(inputs, "inputs", ndim=2, last=self.n_inputs, dims=f"(B, {self.n_inputs})")
        check_tensor(emitted, "emitted", ndim=2, last=self.n_outputs, dims=f"(B, {self.n_outputs})")
        for name, t in (("inputs", inputs), ("emitted", emitted)) + ((("reward", reward),) if isinstance(reward, Tensor) else ()):
            if t.device != self.weight.device:
                raise ValueError(f"{name} is on {t.device} but the gating network is on {self.weight.device}")
            check_floating(t, name)
        check_finite(inputs, "inputs")
        check_finite(emitted, "emitted")
        if emitted.shape[0] != inputs.shape[0]:
            raise ValueError(f"emitted must have the batch size of inputs ({inputs.shape[0]}), got shape {tuple(emitted.shape)}")
        if inputs.shape[0] == 0:
            raise ValueError("inputs is an empty batch: there is nothing to learn from")
        reward = torch.as_tensor(reward, dtype=self.weight.dtype, device=self.weight.device).reshape(-1)
        check_finite(reward, "reward")
        if reward.numel() == 1:
            reward = reward.expand(inputs.shape[0])
        if reward.shape[0] != inputs.shape[0]:
            raise ValueError(f"reward must hold one value per sample ({inputs.shape[0]}), got {reward.numel()}")
        inputs = inputs.to(self.weight.dtype)
        if gates is not None:
            check_tensor(gates, "gates", ndim=2, last=self.n_outputs, dims=f"(B, {self.n_outputs})")
            gates = gates.to(self.weight.dtype)
        if baseline is not None:
            baseline = torch.as_tensor(baseline, dtype=self.weight.dtype, device=self.weight.device).reshape(-1)
            check_finite(baseline, "baseline")
            if baseline.shape != reward.shape:
                raise ValueError(f"baseline must hold one value per sample ({reward.shape[0]}), got {baseline.numel()}")
        return self._learn(inputs, emitted.to(self.weight.dtype), reward, gates, baseline, refuse_overflow=True)

    def _learn(self, inputs: Tensor, emitted: Tensor, reward: Tensor, gates: Tensor | None,
               baseline: Tensor | None = None, *, refuse_overflow: bool = False) -> Tensor:
        """:meth:`learn_` without the input checks: ``dw_ij = lr mean_b q_b post_bi (x_bj - w_ij)``.
        With ``refuse_overflow`` an update that overflows (finite inputs, a non-finite step) raises
        ``FloatingPointError`` before any weight moves."""
        if baseline is not None:
            modulation = reward - baseline
        elif self.baseline_rate > 0:
            modulation = reward - self.reward_baseline
        else:
            modulation = reward
        if self.post == "fluctuation":
            post = emitted - (self(inputs) if gates is None else gates)
        else:
            post = emitted
        credit = post * modulation[:, None]  # (B, 2)
        # sum_b credit_bi (x_bj - w_ij), then the batch mean
        delta = (credit.T @ inputs).sub_(credit.sum(0)[:, None] * self.weight)
        if refuse_overflow and not bool(torch.isfinite(delta).all()):
            raise FloatingPointError("the gating update overflows (reward x gate fluctuation x input is not finite); "
                                     "no weight was changed: scale the reward or the gates down")
        self.weight.add_(delta, alpha=self.lr / inputs.shape[0]).clamp_(self.min_weight, self.max_weight)
        if self.baseline_rate > 0 and baseline is None:
            self.reward_baseline.lerp_(reward.mean(), self.baseline_rate)
        self.n_updates.add_(1)
        return modulation

    def extra_repr(self) -> str:
        return (f"n_inputs={self.n_inputs}, n_outputs={self.n_outputs}, gain={self.gain}, lr={self.lr}, "
                f"exploration_std={self.exploration_std}, max_gate={self.max_gate}, post={self.post!r}, "
                f"baseline_rate={self.baseline_rate}")
