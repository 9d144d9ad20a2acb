"""Place cells of Strösslin et al. 2002, section 3.3, and the idiothetic place code they are
calibrated against (Arleo & Gerstner 2000).

- Allothetic place cells: at each new location a place cell is created and linked to the most
  active view cells and tactile cells; its synapses learn by eq. (2). Its rate is eq. (5), the
  gated sum of the weighted means of its visual and its tactile inputs:

      r_i = g_VC * sum_{j in VC} w_ij r_j / sum_{j in VC} w_ij + g_TC * sum_{j in TC} w_ij r_j / sum_{j in TC} w_ij

- Idiothetic place cells: Gaussian tuning to the path-integrated (odometry) position,
  ``r_i = exp(-|p - c_i|^2 / (2 sigma^2))``, with ``c_i`` the position estimate at the cell's creation.
  They are the reference: they say when a location is new, teach the allothetic synapses, and
  give every place cell its field centre.
- Reading the code (the functions of :mod:`torchgf.functional.place_cells`): the population
  vector (``population_vector``), the spread of the activity around its centre of mass
  (``place_code_spread``, ``sigma_pc`` of eq. 6) and the population activity
  (``population_activity``, ``act_pc`` of eq. 6).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from torchgf._checks import MAX_CAPACITY, MAX_FAN_IN, check_finite, check_floating, check_number, check_size, check_tensor
from torchgf.functional import place_cells as F
from torchgf.nn.hebbian import GrowingBuffersMixin, HebbianSynapses, _deprecated, check_steps_finite

__all__ = ["AllotheticPlaceCells", "IdiotheticPlaceCells"]  # the functions: torchgf.functional.place_cells


class IdiotheticPlaceCells(GrowingBuffersMixin, nn.Module):
    r"""The path-integration place code: Gaussian tuning to the odometry position.

    Args:
        sigma: the field width (m).
        creation_threshold: :meth:`is_new` says a location is new when no cell's rate reaches it.
        capacity: cells preallocated (grows when full).

    Shape:
        - forward: positions ``(B, 2)`` (m) -> ``(B, N)``.

    Attributes:
        centres: buffer ``(capacity, 2)``, the field centres (m).
        n_active: buffer ``()`` long.
    """

    _growing = ("centres",)

    def __init__(self, sigma: float = 0.06, creation_threshold: float = 0.5, capacity: int = 128, *,
                 device=None, dtype=None) -> None:
        super().__init__()
        self.sigma = check_number(sigma, "sigma", low=0.0, low_open=True)
        self.creation_threshold = check_number(creation_threshold, "creation_threshold", low=0.0, high=1.0,
                                               low_open=True, high_open=True)
        check_size(capacity, "capacity", MAX_CAPACITY)
        self.register_buffer("centres", torch.zeros(capacity, 2, device=device, dtype=dtype))
        self.register_buffer("n_active", torch.zeros((), dtype=torch.long, device=device))
        self._n = 0

    @property
    def active_centres(self) -> Tensor:
        """``(N, 2)``: the centres of the cells created so far (m)."""
        return self.centres[: self._n]

    def _after_load(self) -> None:
        self._n = int(self.n_active)

    def reset_state(self) -> None:
        self.centres.zero_()
        self.n_active.zero_()
        self._n = 0

    def forward(self, position: Tensor) -> Tensor:
        return F.idiothetic_place_rate(position, self.centres[: self._n], self.sigma)

    def is_new(self, position: Tensor) -> bool:
        """Whether ``position`` ``(2,)`` is a new location (no cell active above the threshold)."""
        check_tensor(position, "position", ndim=1, last=2, dims="(2,)")
        if self._n == 0:
            return True
        return float(self(position[None]).max()) < self.creation_threshold

    @torch.no_grad()
    def create(self, position: Tensor) -> int:
        """Create a cell centred on ``position`` ``(2,)`` (m); return its index."""
        check_tensor(position, "position", ndim=1, last=2, dims="(2,)")
        check_finite(position, "position")
        row = self._n
        if row >= self.centres.shape[0]:
            self._grow_buffers(2 * self.centres.shape[0])
        self.centres[row] = position.to(self.centres.dtype)
        self._n = row + 1
        self.n_active.fill_(self._n)
        return row

    def extra_repr(self) -> str:
        return f"sigma={self.sigma:g}, creation_threshold={self.creation_threshold:g}, n_cells={self._n}"


class AllotheticPlaceCells(GrowingBuffersMixin, nn.Module):
    r"""Allothetic place cells, eq. (5): gated view-cell and tactile-cell inputs.

    Args:
        visual_fan_in: the most view cells one place cell listens to.
        tactile_fan_in: the most tactile cells one place cell listens to.
        min_rate: only sensory cells with a rate above this at the place cell's creation connect
            ("the most active sensory cells").
        lr: the learning rate of eq. (2) for :meth:`learn_`.
        capacity: cells preallocated.

    Shape:
        - forward: view-cell rates ``(B, N_vc)``, tactile-cell rates ``(B, N_tc)``, gates
          ``(B, 2)`` -> ``(B, N)``.
        - terms: the same inputs -> ``(visual_term, tactile_term)``, each ``(B, N)``.

    Attributes:
        visual, tactile: :class:`~torchgf.nn.hebbian.HebbianSynapses` from the view and tactile cells.
        centres: buffer ``(capacity, 2)``, the field centre (the idiothetic position estimate at
            creation, m) of each place cell.
    """

    _growing = ("centres",)

    def __init__(self, visual_fan_in: int = 8, tactile_fan_in: int = 8, min_rate: float = 0.5, lr: float = 0.05,
                 capacity: int = 128, *, device=None, dtype=None) -> None:
        super().__init__()
        self.lr = check_number(lr, "lr", low=0.0)
        check_size(visual_fan_in, "visual_fan_in", MAX_FAN_IN)
        check_size(tactile_fan_in, "tactile_fan_in", MAX_FAN_IN)
        self.visual = HebbianSynapses(visual_fan_in, capacity, min_rate=min_rate, device=device, dtype=dtype)
        self.tactile = HebbianSynapses(tactile_fan_in, capacity, min_rate=min_rate, device=device, dtype=dtype)
        self.register_buffer("centres", torch.zeros(capacity, 2, device=device, dtype=dtype))

    @property
    def n_cells(self) -> int:
        return self.visual.n_cells

    @property
    def active_centres(self) -> Tensor:
        return self.centres[: self.n_cells]

    def _after_load(self) -> None:  # the synapse banks keep the cell count
        pass

    def reset_state(self) -> None:
        self.visual.reset_state()
        self.tactile.reset_state()
        self.centres.zero_()

    def terms(self, vc_rates: Tensor, tc_rates: Tensor) -> tuple[Tensor, Tensor]:
        """The weighted mean visual and tactile input of every place cell, each ``(B, N)``."""
        check_tensor(vc_rates, "vc_rates", ndim=2, dims="(B, N_vc)")
        check_tensor(tc_rates, "tc_rates", ndim=2, dims="(B, N_tc)")
        return self.visual.weighted_mean(vc_rates), self.tactile.weighted_mean(tc_rates)

    @property
    def moments(self) -> Tensor:
        """``(N, 4)``: :func:`~torchgf.functional.place_cells.place_code_moments` of the field
        centres, cached until the centres change (what :meth:`readout` sums)."""
        c = self.centres
        key = (self.n_cells, c.data_ptr(), c._version, c.dtype, c.device)
        if getattr(self, "_moments_key", None) != key:
            self._moments_cache = F.place_code_moments(c[: self.n_cells])
            self._moments_key = key
        return self._moments_cache

    def readout(self, rates: Tensor, threshold: float = 0.0) -> tuple[Tensor, Tensor, Tensor]:
        """Population vector, spread and activity of place-cell ``rates`` ``(B, N)``
        (:func:`~torchgf.functional.place_cells.place_code_readout` with the cached :attr:`moments`).

        Returns:
            ``(position (B, 2), spread (B,), activity (B,))``.
        """
        check_tensor(rates, "rates", ndim=2, last=self.n_cells, dims=f"(B, {self.n_cells})")
        return F.place_code_readout(rates, self.moments, threshold=threshold)

    def decode(self, rates: Tensor, threshold: float = 0.0) -> Tensor:
        """The population vector alone (:meth:`readout`'s first output), ``(B, 2)`` (m)."""
        return self.readout(rates, threshold)[0]

    def forward(self, vc_rates: Tensor, tc_rates: Tensor, gates: Tensor) -> Tensor:
        visual, tactile = self.terms(vc_rates, tc_rates)
        check_tensor(gates, "gates", ndim=2, last=2, dims=f"(B={visual.shape[0]}, 2)")
        if gates.shape[0] != visual.shape[0] or tc_rates.shape[0] != vc_rates.shape[0]:
            raise ValueError(f"vc_rates, tc_rates and gates must share the batch size, got {tuple(vc_rates.shape)}, "
                             f"{tuple(tc_rates.shape)}, {tuple(gates.shape)}")
        if gates.device != visual.device:
            raise ValueError(f"gates is on {gates.device} but the place cells are on {visual.device}")
        check_floating(gates, "gates")
        return F.allothetic_place_rate(visual, tactile, gates.to(visual.dtype))

    @torch.no_grad()
    def create(self, vc_rates: Tensor, tc_rates: Tensor, centre: Tensor) -> int | list[int]:
        """Create a place cell linked to the most active view cells ``(N_vc,)`` and tactile cells
        ``(N_tc,)``, with field centre ``centre`` ``(2,)`` (m); return its index. With rates
        ``(S, N_vc)`` and ``(S, N_tc)``: S cells sharing the centre, as S calls would make them
        (returns their indices)."""
        check_tensor(centre, "centre", ndim=1, last=2, dims="(2,)")
        check_finite(centre, "centre")
        if vc_rates.ndim != tc_rates.ndim or (vc_rates.ndim == 2 and vc_rates.shape[0] != tc_rates.shape[0]):
            raise ValueError(f"vc_rates and tc_rates must both be (N,) or (S, N) with one S, got shapes "
                             f"{tuple(vc_rates.shape)} and {tuple(tc_rates.shape)}")
        rows = self.visual.connect(vc_rates)
        self.tactile.connect(tc_rates)
        last = rows if isinstance(rows, int) else rows[-1]
        if last >= self.centres.shape[0]:
            capacity = self.centres.shape[0]
            while capacity <= last:
                capacity *= 2
            self._grow_buffers(capacity)
        first = rows if isinstance(rows, int) else rows[0]
        self.centres[first:last + 1] = centre.to(self.centres.dtype)
        return rows

    @torch.no_grad()
    def learn_(self, vc_rates: Tensor, tc_rates: Tensor, post_rates: Tensor) -> None:
        """Eq. (2) on both synapse groups, with ``post_rates`` ``(B, N)`` as postsynaptic activity
        (during exploration: the idiothetic place code). A step that would leave a non-finite
        weight in either group is refused before any weight of either moves."""
        for name, rates in (("vc_rates", vc_rates), ("tc_rates", tc_rates), ("post_rates", post_rates)):
            check_tensor(rates, name, ndim=2, dims="(B, N)")
        steps = self.visual._step(vc_rates, post_rates, self.lr), self.tactile._step(tc_rates, post_rates, self.lr)
        check_steps_finite(steps, "AllotheticPlaceCells.learn_ (eq. 2)", self.lr,
                           (("vc_rates", vc_rates), ("tc_rates", tc_rates), ("post_rates", post_rates)))
        for bank, new in zip((self.visual, self.tactile), steps):
            if new is not None:
                bank._write(new)

    @torch.no_grad()
    def learn_sequence_(self, vc_rates: Tensor, tc_rates: Tensor, post_rates: Tensor) -> None:
        """:meth:`learn_` for each row of ``(T, N_vc)``, ``(T, N_tc)`` and ``(T, N)`` rates in turn, bit
        for bit, the rows checked and gathered once
        (:meth:`HebbianSynapses.learn_sequence_ <torchgf.nn.hebbian.HebbianSynapses.learn_sequence_>`);
        both modalities are checked before either learns, and a sequence that would leave a
        non-finite weight in either is refused before any weight of either moves."""
        self.visual.check_rows(vc_rates, post_rates, self.lr, "vc_rates")
        self.tactile.check_rows(tc_rates, post_rates, self.lr, "tc_rates")
        steps = (self.visual._sequence(vc_rates, post_rates, self.lr, "vc_rates"),
                 self.tactile._sequence(tc_rates, post_rates, self.lr, "tc_rates"))
        check_steps_finite(steps, "AllotheticPlaceCells.learn_sequence_ (eq. 2)", self.lr,
                           (("vc_rates", vc_rates), ("tc_rates", tc_rates), ("post_rates", post_rates)))
        for bank, new in zip((self.visual, self.tactile), steps):
            if new is not None:
                bank._write(new)

    def learn_rows_(self, vc_rates: Tensor, tc_rates: Tensor, post_rates: Tensor) -> None:
        """Deprecated alias of :meth:`learn_sequence_`."""
        _deprecated("AllotheticPlaceCells.learn_rows_", "AllotheticPlaceCells.learn_sequence_")
        self.learn_sequence_(vc_rates, tc_rates, post_rates)

    def extra_repr(self) -> str:
        return f"lr={self.lr}, n_cells={self.n_cells}"
