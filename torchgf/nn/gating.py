"""The gating network of Strösslin et al. 2002, section 3.3 and Fig. 2b, and its reward.

Five input neurons (mUV, mUT, mMM: the mean unimodal-visual, unimodal-tactile and multimodal SC
activity; rV: the mean brightness of the raw camera image; rT: the mean proximity input) are fully
connected to two output neurons whose rates are the gates ``g_VC`` and ``g_TC`` of eq. (5). The
weights learn by eq. (2) times a reward ``q`` that rates the allothetic place code (eq. 6,
:class:`PlaceCodeReward`). Learning needs exploration: the place code is built with the gates
``g + xi`` (``xi`` Gaussian) and its reward modulates the update.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_floating, check_number, check_size, check_step_finite, check_tensor
from torchgf.functional.gating import GATING_INPUTS, gating_inputs, gating_reward, path_integration_agreement
from torchgf.functional.hebbian import _signed_hebbian_update

__all__ = [  # the functions are re-exported from torchgf.functional.gating
    "GATING_INPUTS",
    "GatingNetwork",
    "PlaceCodeReward",
    "gating_inputs",
    "gating_reward",
    "path_integration_agreement",
]


class PlaceCodeReward(nn.Module):
    r"""Eq. (6) with its six constants: ``forward(spread, activity) -> q``.

    Args:
        sigma_opt, sigma_size, d_size, act_opt, sigma_act, d_act: see :func:`gating_reward`
            (:class:`~torchgf.models.SpatialLearningModel` calibrates them against the idiothetic
            code); ``d_act`` 0, because with both offsets positive the product rewards codes that
            are disperse *and* at a wrong activity.

    Shape:
        - forward: ``(B,)``, ``(B,)`` -> ``(B,)``.
    """

    def __init__(self, sigma_opt: float = 0.085, sigma_size: float = 0.085, d_size: float = 0.5,
                 act_opt: float = 0.04, sigma_act: float = 0.04, d_act: float = 0.0) -> None:
        super().__init__()
        self.sigma_opt = check_number(sigma_opt, "sigma_opt", low=0.0)
        self.sigma_size = check_number(sigma_size, "sigma_size", low=0.0, low_open=True)
        self.d_size = check_number(d_size, "d_size")
        self.act_opt = check_number(act_opt, "act_opt", low=0.0)
        self.sigma_act = check_number(sigma_act, "sigma_act", low=0.0, low_open=True)
        self.d_act = check_number(d_act, "d_act")

    @property
    def constants(self) -> dict:
        """The six constants, as :func:`gating_reward` takes them."""
        return {"sigma_opt": self.sigma_opt, "sigma_size": self.sigma_size, "d_size": self.d_size,
                "act_opt": self.act_opt, "sigma_act": self.sigma_act, "d_act": self.d_act}

    def forward(self, spread: Tensor, activity: Tensor) -> Tensor:
        return gating_reward(spread, activity, **self.constants)

    def extra_repr(self) -> str:
        return (f"sigma_opt={self.sigma_opt:g}, sigma_size={self.sigma_size:g}, d_size={self.d_size:g}, "
                f"act_opt={self.act_opt:g}, sigma_act={self.sigma_act:g}, d_act={self.d_act:g}")


#: The forms of eq. (2)'s decay term under a signed modulation (:class:`GatingNetwork`'s ``decay``).
DECAYS = ("modulated", "bounded", "none")


class GatingNetwork(nn.Module):
    r"""Five inputs fully connected to two gates, trained by reward-modulated Hebbian learning.

    The gates are ``g = clamp(gain * W x, 0, max_gate)``: linear output neurons with gain ``gain``
    (the Hebbian fixed point ``w_ij -> r_j`` keeps the weights on the scale of the inputs, the gain
    sets the scale of the gates). The update is eq. (2) times the reward, averaged over the batch
    (``decay`` names the form of eq. 2's decay term under a signed reward).

    Args:
        n_inputs: 5 (mUV, mUT, mMM, rV, rT).
        n_outputs: 2 (g_VC, g_TC).
        initial_weight: every weight's value after :meth:`reset_state`; 0.01 starts the gates at
            ``gain * 0.01 * sum x`` (about 0.06 in light): with 0.05 the starting code was far too
            active, eq. (6)'s activity bracket was flat at 0 and the reward did not grow.
        gain: the output neurons' gain; 10 lets a light gate reach the activity eq. (6) rewards
            (``w -> x`` bounds the gates by ``gain * |x|^2``, ``|x|^2`` about 0.19 in light; with 2 they
            stayed below 0.4).
        lr: the learning rate ``eta``.
        exploration_std: the spread of the exploratory noise added to the gates while learning
            (0.05: a few per cent of gates of that scale).
        max_gate: the largest gate value.
        post: which postsynaptic rate the rule credits: ``"fluctuation"``, the exploratory part of
            the gate (node perturbation, which follows the gradient of the expected reward), or
            ``"rate"``, the emitted gate (eq. 2 literally: the weights then moved toward the inputs
            whatever the reward's sign and the reward did not grow).
        baseline_rate: the rate of the running mean of the reward that :meth:`learn_` subtracts
            when no ``baseline`` is given (0: the raw reward).
        decay: eq. (2)'s decay term ``-r_i w_ij`` under the signed modulation ``c = r_i q``:
            ``"modulated"``, eq. (2) times ``q`` as the paper writes it (``dw = eta c (r_j - w)``:
            a negative ``c`` moves ``w`` *away* from ``r_j``, so a weight above its input climbs
            against the reward to ``max_weight``, and one below it sinks to ``min_weight``);
            ``"bounded"`` (``dw = eta (c r_j - |c| w)``: the decay always pulls toward 0, and for
            ``c > 0`` it is eq. 2); ``"none"`` (``dw = eta c r_j``, eq. (2)'s Hebbian product
            without its decay: with ``post="fluctuation"`` the node-perturbation rule, whose mean
            step on the gate follows the gradient of the expected reward at every weight,
            Williams 1992). ``"modulated"``, the paper's; what the others do in the gating
            experiment is on its results page.
        min_weight, max_weight: the weights are clipped into this range after each update (-5
            and 5: a weight may be negative, so a rectified gate can be exactly 0 in one context
            and large in another, e.g. vision off where the proximity input is high; with
            ``min_weight=0`` and inputs >= 0 the drive ``W x`` never falls below the rectifier).

    Shape:
        - forward: ``(B, 5)`` -> ``(B, 2)``.

    Attributes:
        weight: buffer ``(2, 5)``, the synaptic weights (row 0 onto g_VC, row 1 onto g_TC).
        reward_baseline: buffer ``()``, the running mean of the reward.
        n_updates: buffer ``()`` long, the number of learning steps taken.

    Examples:
        >>> net = GatingNetwork()
        >>> net(torch.tensor([[0.1, 0.0, 0.0, 0.5, 0.0]]))
        tensor([[0.0600, 0.0600]])
    """

    def __init__(self, n_inputs: int = 5, n_outputs: int = 2, *, initial_weight: float = 0.01, gain: float = 10.0,
                 lr: float = 1.0, exploration_std: float = 0.05, max_gate: float = 4.0, post: str = "fluctuation",
                 baseline_rate: float = 0.05, decay: str = "modulated", min_weight: float = -5.0, max_weight: float = 5.0,
                 device=None, dtype=None) -> None:
        super().__init__()
        # the gating network's sizes: a handful of neurons (5 -> 2 in the paper); 1024 bounds the weight
        check_size(n_inputs, "n_inputs", 1024)
        check_size(n_outputs, "n_outputs", 1024)
        if post not in ("rate", "fluctuation"):
            raise ValueError(f"post must be 'rate' or 'fluctuation', got {post!r}")
        if decay not in DECAYS:
            raise ValueError(f"decay must be one of {DECAYS}, got {decay!r}")
        self.decay = decay
        self.n_inputs = int(n_inputs)
        self.n_outputs = int(n_outputs)
        self.min_weight = check_number(min_weight, "min_weight")
        self.max_weight = check_number(max_weight, "max_weight", low=self.min_weight, low_open=True)
        self.initial_weight = check_number(initial_weight, "initial_weight", low=self.min_weight, high=self.max_weight)
        self.gain = check_number(gain, "gain", low=0.0, low_open=True)
        self.lr = check_number(lr, "lr", low=0.0)
        self.exploration_std = check_number(exploration_std, "exploration_std", low=0.0)
        self.max_gate = check_number(max_gate, "max_gate", low=0.0, low_open=True)
        self.post = post
        self.baseline_rate = check_number(baseline_rate, "baseline_rate", low=0.0, high=1.0)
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
        return self._gates(inputs.to(self.weight.dtype))

    def _gates(self, inputs: Tensor) -> Tensor:
        return (inputs @ self.weight.T).mul_(self.gain).clamp_(0.0, self.max_gate)

    def explore(self, gates: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """The gates with exploratory Gaussian noise (std ``exploration_std``), clipped to ``[0, max_gate]``."""
        noise = torch.randn(gates.shape, generator=generator, device=gates.device, dtype=gates.dtype)
        return (gates + self.exploration_std * noise).clamp(0.0, self.max_gate)

    @torch.no_grad()
    def learn_(self, inputs: Tensor, emitted: Tensor, reward: Tensor | float, gates: Tensor | None = None,
               baseline: Tensor | None = None) -> Tensor:
        """One reward-modulated Hebbian step (eq. 2 times ``q``), averaged over the batch; a step
        that would leave a non-finite weight (a non-finite input, or an overflowing ``lr``) is
        refused before any weight moves.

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
        inputs, emitted, reward, gates, baseline = self._checked(inputs, emitted, reward, gates, baseline)
        if gates is None and self.post == "fluctuation":
            gates = self(inputs)
        modulation, new = self._step(inputs, emitted, reward, gates, baseline)
        check_step_finite(new, "GatingNetwork.learn_ (eq. 2 times the reward)", self.lr,
                          (("inputs", inputs), ("emitted", emitted), ("reward", reward), ("gates", gates),
                           ("baseline", baseline)))
        self._commit(new, reward, baseline)
        return modulation

    def _step(self, inputs: Tensor, emitted: Tensor, reward: Tensor, gates: Tensor | None,
              baseline: Tensor | None) -> tuple[Tensor, Tensor]:
        """The modulation and the weights after one step, computed, not written."""
        if baseline is not None:
            modulation = reward - baseline
        elif self.baseline_rate > 0:
            modulation = reward - self.reward_baseline
        else:
            modulation = reward
        post = emitted - gates if self.post == "fluctuation" else emitted
        delta = _signed_hebbian_update(self.weight, inputs, post * modulation[:, None], self.decay)
        new = torch.add(self.weight, delta, alpha=self.lr / inputs.shape[0]).clamp_(self.min_weight, self.max_weight)
        return modulation, new

    def _commit(self, new: Tensor, reward: Tensor, baseline: Tensor | None) -> None:
        self.weight.copy_(new)
        if self.baseline_rate > 0 and baseline is None:
            self.reward_baseline.lerp_(reward.mean(), self.baseline_rate)
        self.n_updates.add_(1)

    @torch.no_grad()
    def learn_sequence_(self, inputs: Tensor, rate, generator: torch.Generator | None = None
                        ) -> tuple[Tensor, Tensor, Tensor]:
        """One step per row of ``inputs`` ``(T, 5)``, in turn: the gates ``(1, 2)`` from the current
        weights, exploration (:meth:`explore`), then ``rate(t, emitted, gates) -> (reward, baseline)``
        (each ``(1,)``; ``baseline`` may be ``None``) rates the place code those gates give, and the
        step of :meth:`learn_` follows, bit for bit.

        ``inputs`` is checked once (shape, dtype, device, finite), the rows run unchecked; a
        sequence that would leave a non-finite weight is refused as a whole (no weight, baseline
        or step count moves; the weights are looked at once, at the end: the clamp turns an
        overflow into the bound, and a NaN stays NaN).

        Returns:
            the stacked gates ``(T, 2)``, emitted gates ``(T, 2)`` and rewards ``(T,)``.
        """
        check_tensor(inputs, "inputs", ndim=2, last=self.n_inputs, dims=f"(T, {self.n_inputs})")
        if inputs.device != self.weight.device:
            raise ValueError(f"inputs is on {inputs.device} but the gating network is on {self.weight.device}")
        check_floating(inputs, "inputs")
        check_finite(inputs, "inputs")
        inputs = inputs.to(self.weight.dtype)
        saved = self.weight.clone(), self.reward_baseline.clone(), self.n_updates.clone()
        gates_, emitted_, rewards = [], [], []
        for t in range(inputs.shape[0]):
            x = inputs[t:t + 1]
            gates = self._gates(x)
            emitted = self.explore(gates, generator)
            reward, baseline = rate(t, emitted, gates)
            _, new = self._step(x, emitted, reward, gates, baseline)
            self._commit(new, reward, baseline)
            gates_.append(gates)
            emitted_.append(emitted)
            rewards.append(reward)
        if not bool(torch.isfinite(self.weight).all()):
            self.weight.copy_(saved[0])
            self.reward_baseline.copy_(saved[1])
            self.n_updates.copy_(saved[2])
            raise FloatingPointError(f"GatingNetwork.learn_sequence_ (eq. 2 times the reward): the sequence at "
                                     f"lr={self.lr:g} would leave non-finite weights; it was refused: no weight "
                                     f"was changed (lower lr, or scale the rewards down)")
        if not rewards:
            empty = inputs.new_zeros(0, self.n_outputs)
            return empty, empty.clone(), inputs.new_zeros(0)
        return torch.cat(gates_), torch.cat(emitted_), torch.cat(rewards)

    def _checked(self, inputs, emitted, reward, gates, baseline):
        """:meth:`learn_`'s arguments checked and in the weights' dtype, the reward one per sample."""
        check_tensor(inputs, "inputs", ndim=2, last=self.n_inputs, dims=f"(B, {self.n_inputs})")
        check_tensor(emitted, "emitted", ndim=2, last=self.n_outputs, dims=f"(B, {self.n_outputs})")
        for name, t in (("inputs", inputs), ("emitted", emitted)) + ((("reward", reward),) if isinstance(reward, Tensor) else ()):
            if t.device != self.weight.device:
                raise ValueError(f"{name} is on {t.device} but the gating network is on {self.weight.device}")
            check_floating(t, name)
        if emitted.shape[0] != inputs.shape[0]:
            raise ValueError(f"emitted must have the batch size of inputs ({inputs.shape[0]}), got shape {tuple(emitted.shape)}")
        if inputs.shape[0] == 0:
            raise ValueError("inputs is an empty batch: there is nothing to learn from")
        w = self.weight
        reward = torch.as_tensor(reward, dtype=w.dtype, device=w.device).reshape(-1)
        if reward.numel() == 1:
            reward = reward.expand(inputs.shape[0])
        if reward.shape[0] != inputs.shape[0]:
            raise ValueError(f"reward must hold one value per sample ({inputs.shape[0]}), got {reward.numel()}")
        inputs, emitted = inputs.to(w.dtype), emitted.to(w.dtype)
        if gates is not None:
            check_tensor(gates, "gates", ndim=2, last=self.n_outputs, dims=f"(B, {self.n_outputs})")
            gates = gates.to(w.dtype)
        if baseline is not None:
            baseline = torch.as_tensor(baseline, dtype=w.dtype, device=w.device).reshape(-1)
            if baseline.shape != reward.shape:
                raise ValueError(f"baseline must hold one value per sample ({reward.shape[0]}), got {baseline.numel()}")
        return inputs, emitted, reward, gates, baseline

    def extra_repr(self) -> str:
        return (f"n_inputs={self.n_inputs}, n_outputs={self.n_outputs}, gain={self.gain}, lr={self.lr}, "
                f"exploration_std={self.exploration_std}, max_gate={self.max_gate}, post={self.post!r}, "
                f"decay={self.decay!r}, min_weight={self.min_weight}, max_weight={self.max_weight}, "
                f"baseline_rate={self.baseline_rate}")
