"""The superior colliculus (SC) model of Strösslin et al. 2002, section 3.2 and Fig. 2a.

Sensory cells project to the SC's input layer of unimodal visual (UV) and unimodal tactile (UT)
cells, which project to multimodal (MM) cells in its output layer. Whenever the robot receives
strong visual and strong tactile input at once (and no multimodal cell codes the situation yet),
it creates a UV cell linked to the most active view cells, a UT cell linked to the most active
tactile cells, and an MM cell linked to the most active unimodal cells. Synapses learn by eq. (2).

- unimodal rate, eq. (3): ``r_i = sum_j w_ij r_j / sum_j w_ij``;
- multimodal rate, eq. (4): ``r_i = tanh(k * UV_i * UT_i)``, with ``UV_i`` and ``UT_i`` the
  weighted means (eq. 3) of the cell's UV and UT inputs, so both modalities must be active.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor, nn

from torchgf._checks import MAX_CAPACITY, MAX_FAN_IN, check_number, check_size, check_tensor
from torchgf.functional.superior_colliculus import multimodal_rate
from torchgf.nn.hebbian import HebbianSynapses, all_or_nothing, check_steps_finite

__all__ = [  # multimodal_rate is re-exported from torchgf.functional.superior_colliculus
    "MultimodalCells",
    "SuperiorColliculus",
    "SuperiorColliculusActivity",
    "UnimodalCells",
    "multimodal_rate",
]


class UnimodalCells(nn.Module):
    r"""Unimodal SC cells (UV or UT): each linked to the most active sensory cells of one modality
    at its creation; rate eq. (3), learning eq. (2).

    Args:
        fan_in: the most sensory cells one unimodal cell listens to.
        capacity: cells preallocated (the buffers grow when full).

    Shape:
        - forward: sensory rates ``(B, M)`` -> ``(B, N)``.

    Attributes:
        synapses: :class:`~torchgf.nn.hebbian.HebbianSynapses`, the sensory -> unimodal synapses.
    """

    def __init__(self, fan_in: int = 8, capacity: int = 32, *, device=None, dtype=None) -> None:
        super().__init__()
        self.synapses = HebbianSynapses(fan_in, capacity, device=device, dtype=dtype)

    @property
    def n_cells(self) -> int:
        return self.synapses.n_cells

    def reset_state(self) -> None:
        self.synapses.reset_state()

    def forward(self, sensory_rates: Tensor) -> Tensor:
        check_tensor(sensory_rates, "sensory_rates", ndim=2, dims="(B, M)")
        return self.synapses.weighted_mean(sensory_rates)

    def create(self, sensory_rates: Tensor) -> int:
        """Create a cell linked to the most active sensory cells of ``sensory_rates`` ``(M,)``."""
        return self.synapses.connect(sensory_rates)

    def learn_(self, sensory_rates: Tensor, lr: float) -> Tensor:
        """Eq. (2) with the cells' own rates as postsynaptic activity; returns those rates ``(B, N)``
        (a step that would leave a non-finite weight, from a non-finite rate or an overflowing
        ``lr``, is refused before any weight moves)."""
        check_tensor(sensory_rates, "sensory_rates", ndim=2, dims="(B, M)")
        rates, new = self._step(sensory_rates, lr)
        check_steps_finite([new], "UnimodalCells.learn_ (eq. 2)", lr, (("sensory_rates", sensory_rates),))
        if new is not None:
            self.synapses._write(new)
        return rates

    def _step(self, sensory_rates: Tensor, lr: float) -> tuple[Tensor, Tensor | None]:
        """The cells' rates and their synapses' weights after the step, computed, not written."""
        synapses = self.synapses
        gathered = synapses.gather(sensory_rates)  # read once, for the rates and for the rule
        rates = synapses.gathered_mean(gathered)
        return rates, synapses._step(sensory_rates, rates, lr, gathered)


class MultimodalCells(nn.Module):
    r"""Multimodal SC cells: each linked to the most active UV and UT cells at its creation;
    rate eq. (4), learning eq. (2).

    Args:
        k: the gain constant of eq. (4).
        fan_in: the most UV (and, separately, UT) cells one multimodal cell listens to.
        capacity: cells preallocated.

    Shape:
        - forward: ``(B, N_uv)``, ``(B, N_ut)`` -> ``(B, N)``.
    """

    def __init__(self, k: float = 3.0, fan_in: int = 4, capacity: int = 32, *, device=None, dtype=None) -> None:
        super().__init__()
        self.k = check_number(k, "k", low=0.0, low_open=True)
        self.visual = HebbianSynapses(fan_in, capacity, device=device, dtype=dtype)
        self.tactile = HebbianSynapses(fan_in, capacity, device=device, dtype=dtype)

    @property
    def n_cells(self) -> int:
        return self.visual.n_cells

    def reset_state(self) -> None:
        self.visual.reset_state()
        self.tactile.reset_state()

    def forward(self, uv_rates: Tensor, ut_rates: Tensor) -> Tensor:
        check_tensor(uv_rates, "uv_rates", ndim=2, dims="(B, N_uv)")
        check_tensor(ut_rates, "ut_rates", ndim=2, dims="(B, N_ut)")
        return multimodal_rate(self.visual.weighted_mean(uv_rates), self.tactile.weighted_mean(ut_rates), self.k)

    def create(self, uv_rates: Tensor, ut_rates: Tensor) -> int:
        """Create a cell linked to the most active UV cells ``(N_uv,)`` and UT cells ``(N_ut,)``."""
        i = self.visual.connect(uv_rates)
        j = self.tactile.connect(ut_rates)
        assert i == j
        return i

    def learn_(self, uv_rates: Tensor, ut_rates: Tensor, lr: float) -> Tensor:
        """Eq. (2) on both synapse groups with the cells' rates as postsynaptic activity; a step
        that would leave a non-finite weight in either group is refused before any weight of
        either moves."""
        check_tensor(uv_rates, "uv_rates", ndim=2, dims="(B, N_uv)")
        check_tensor(ut_rates, "ut_rates", ndim=2, dims="(B, N_ut)")
        rates, steps = self._step(uv_rates, ut_rates, lr)
        check_steps_finite(steps, "MultimodalCells.learn_ (eq. 2)", lr, (("uv_rates", uv_rates), ("ut_rates", ut_rates)))
        self._write(steps)
        return rates

    def _step(self, uv_rates: Tensor, ut_rates: Tensor, lr: float) -> tuple[Tensor, tuple]:
        """The cells' rates and both synapse groups' weights after the step, computed, not written."""
        visual, tactile = self.visual, self.tactile
        uv_at_synapses, ut_at_synapses = visual.gather(uv_rates), tactile.gather(ut_rates)
        rates = multimodal_rate(visual.gathered_mean(uv_at_synapses), tactile.gathered_mean(ut_at_synapses), self.k)
        return rates, (visual._step(uv_rates, rates, lr, uv_at_synapses), tactile._step(ut_rates, rates, lr, ut_at_synapses))

    def _write(self, steps: tuple) -> None:
        for bank, new in zip((self.visual, self.tactile), steps):
            if new is not None:
                bank._write(new)


class SuperiorColliculusActivity(NamedTuple):
    """The rates of the three SC populations, each ``(B, N_population)``."""

    unimodal_visual: Tensor
    unimodal_tactile: Tensor
    multimodal: Tensor

    def means(self) -> Tensor:
        """``(B, 3)``: the mean UV, UT and MM activity (mUV, mUT, mMM; 0 for an empty population)."""
        cols = [r.mean(-1) if r.shape[-1] else r.new_zeros(r.shape[0]) for r in self]
        return torch.stack(cols, dim=-1)


class SuperiorColliculus(nn.Module):
    r"""The SC model of Fig. 2a: unimodal visual and tactile cells and multimodal cells.

    Args:
        visual_threshold: the visual input strength (the mean image brightness, in ``[0, 1]``)
            above which the visual input counts as strong.
        tactile_threshold: the tactile input strength (the largest scaled proximity value, in
            ``[0, 1]``) above which the tactile input counts as strong.
        novelty_threshold: new cells are made only while every multimodal cell's rate is below this.
        k: the gain constant of eq. (4).
        unimodal_fan_in: the most sensory cells a unimodal cell listens to.
        multimodal_fan_in: the most UV (and UT) cells a multimodal cell listens to.
        lr: the learning rate of eq. (2) for all SC synapses.
        capacity: cells preallocated per population.

    Shape:
        - forward: view-cell rates ``(B, N_vc)``, tactile-cell rates ``(B, N_tc)`` ->
          :class:`SuperiorColliculusActivity`.
    """

    def __init__(self, visual_threshold: float = 0.2, tactile_threshold: float = 0.1, novelty_threshold: float = 0.5,
                 k: float = 3.0, unimodal_fan_in: int = 8, multimodal_fan_in: int = 4, lr: float = 0.05,
                 capacity: int = 32, *, device=None, dtype=None) -> None:
        super().__init__()
        for name, value in (("unimodal_fan_in", unimodal_fan_in), ("multimodal_fan_in", multimodal_fan_in)):
            check_size(value, name, MAX_FAN_IN)
        check_size(capacity, "capacity", MAX_CAPACITY)
        for name, value in (("visual_threshold", visual_threshold), ("tactile_threshold", tactile_threshold),
                            ("novelty_threshold", novelty_threshold)):
            check_number(value, name, low=0.0, high=1.0)
        self.lr = check_number(lr, "lr", low=0.0)
        self.visual_threshold = float(visual_threshold)
        self.tactile_threshold = float(tactile_threshold)
        self.novelty_threshold = float(novelty_threshold)
        self.unimodal_visual = UnimodalCells(unimodal_fan_in, capacity, device=device, dtype=dtype)
        self.unimodal_tactile = UnimodalCells(unimodal_fan_in, capacity, device=device, dtype=dtype)
        self.multimodal = MultimodalCells(k, multimodal_fan_in, capacity, device=device, dtype=dtype)

    def reset_state(self) -> None:
        self.unimodal_visual.reset_state()
        self.unimodal_tactile.reset_state()
        self.multimodal.reset_state()

    def forward(self, vc_rates: Tensor, tc_rates: Tensor) -> SuperiorColliculusActivity:
        uv = self.unimodal_visual(vc_rates)
        ut = self.unimodal_tactile(tc_rates)
        return SuperiorColliculusActivity(uv, ut, self.multimodal(uv, ut))

    @torch.no_grad()
    def explore(self, vc_rates: Tensor, tc_rates: Tensor, visual_strength: float, tactile_strength: float) -> bool:
        """One exploration step for one sample: create cells on strong simultaneous input, then learn.

        Args:
            vc_rates: ``(N_vc,)`` view-cell rates.
            tc_rates: ``(N_tc,)`` tactile-cell rates.
            visual_strength: the visual input strength (mean image brightness, ``[0, 1]``).
            tactile_strength: the tactile input strength (largest scaled proximity, ``[0, 1]``).

        A learning step that would leave a non-finite weight (from a non-finite rate, or an
        overflowing ``lr``) is refused before any weight of the three populations moves; the
        rates' values are not read otherwise (no host sync beyond that of the step's result).

        Returns:
            whether new UV, UT and MM cells were created.
        """
        check_tensor(vc_rates, "vc_rates", ndim=1, dims="(N_vc,)")
        check_tensor(tc_rates, "tc_rates", ndim=1, dims="(N_tc,)")
        # device, dtype and width of both before any weight moves (the visual cells learn first)
        self.unimodal_visual.synapses.check_pre(vc_rates[None], "vc_rates")
        self.unimodal_tactile.synapses.check_pre(tc_rates[None], "tc_rates")
        inputs = (("vc_rates", vc_rates), ("tc_rates", tc_rates))
        created = False
        if (visual_strength > self.visual_threshold and tactile_strength > self.tactile_threshold
                and vc_rates.numel() and tc_rates.numel()):
            act = self(vc_rates[None], tc_rates[None])
            if act.multimodal.shape[1] == 0 or float(act.multimodal.max()) < self.novelty_threshold:
                created = True
        if not created:
            self._learn(vc_rates, tc_rates, inputs)
            return False
        banks = (self.unimodal_visual.synapses, self.unimodal_tactile.synapses, self.multimodal.visual,
                 self.multimodal.tactile)
        with all_or_nothing(banks, inputs):  # the new cells go too if their first step is refused
            self.unimodal_visual.create(vc_rates)
            self.unimodal_tactile.create(tc_rates)
            uv = self.unimodal_visual(vc_rates[None])[0]
            ut = self.unimodal_tactile(tc_rates[None])[0]
            self.multimodal.create(uv, ut)
            self._learn(vc_rates, tc_rates, inputs)
        return True

    def _learn(self, vc_rates: Tensor, tc_rates: Tensor, inputs: tuple) -> None:
        """Eq. (2) on the four synapse groups, their steps computed, checked finite at once, then written."""
        if not self.multimodal.n_cells:
            return
        uv, uv_step = self.unimodal_visual._step(vc_rates[None], self.lr)
        ut, ut_step = self.unimodal_tactile._step(tc_rates[None], self.lr)
        _, mm_steps = self.multimodal._step(uv, ut, self.lr)
        check_steps_finite([uv_step, ut_step, *mm_steps], "SuperiorColliculus.explore (eq. 2)", self.lr, inputs)
        for cells, new in ((self.unimodal_visual, uv_step), (self.unimodal_tactile, ut_step)):
            if new is not None:
                cells.synapses._write(new)
        self.multimodal._write(mm_steps)

    def extra_repr(self) -> str:
        return (f"visual_threshold={self.visual_threshold}, tactile_threshold={self.tactile_threshold}, "
                f"novelty_threshold={self.novelty_threshold}, lr={self.lr}, n_unimodal_visual="
                f"{self.unimodal_visual.n_cells}, n_unimodal_tactile={self.unimodal_tactile.n_cells}, "
                f"n_multimodal={self.multimodal.n_cells}")
