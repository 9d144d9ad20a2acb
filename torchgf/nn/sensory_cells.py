"""Sensory cells of Strösslin et al. 2002, section 3.1: view cells and tactile cells.

At each new location the robot creates a view cell (VC), storing the magnitudes of its Gabor
filter responses, and a tactile cell (TC), storing its eight infrared proximity values scaled to
``[0, 1]``. A cell's activity is eq. (1), a Gaussian of the mean absolute difference between the
current input ``x`` and the stored values ``w_i``:

    r_i = exp(-(1/N sum_j |w_ij - x_j|)^2 / (2 sigma^2))
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from torchgf._checks import MAX_CAPACITY, MAX_FEATURES, check_finite, check_floating, check_number, check_size, check_tensor
from torchgf.functional.sensory_cells import scale_proximity, sensory_cell_activity
from torchgf.nn.hebbian import GrowingBuffersMixin

__all__ = [  # the functions are re-exported from torchgf.functional.sensory_cells
    "SensoryCells",
    "TactileCells",
    "ViewCells",
    "scale_proximity",
    "sensory_cell_activity",
]


class SensoryCells(GrowingBuffersMixin, nn.Module):
    r"""A growing population of sensory cells with activity eq. (1).

    Args:
        n_inputs: D, the number of sensor values each cell stores.
        sigma: the tuning width of eq. (1), in the inputs' units.
        capacity: cells preallocated; the buffers double when full.

    Shape:
        - forward: ``(B, D)`` -> ``(B, N)``, N = :attr:`n_cells`.

    Attributes:
        stored: buffer ``(capacity, D)``, the sensor values stored at each cell's creation.
        n_active: buffer ``()`` long, the number of cells created.

    Examples:
        >>> cells = TactileCells(sigma=0.05)
        >>> cells.create(torch.zeros(8))
        0
        >>> cells(torch.zeros(1, 8))
        tensor([[1.]])
    """

    _growing = ("stored",)

    def __init__(self, n_inputs: int, sigma: float, capacity: int = 64, *, device=None, dtype=None) -> None:
        super().__init__()
        check_size(n_inputs, "n_inputs", MAX_FEATURES)
        check_size(capacity, "capacity", MAX_CAPACITY)
        if dtype is not None and dtype not in (torch.float32, torch.float64):
            raise TypeError(f"dtype must be torch.float32 or torch.float64 (torch.cdist has no {dtype} kernel), "
                            f"got {dtype}")
        self.n_inputs = int(n_inputs)
        self.sigma = check_number(sigma, "sigma", low=0.0, low_open=True)
        self.register_buffer("stored", torch.zeros(capacity, n_inputs, device=device, dtype=dtype))
        self.register_buffer("n_active", torch.zeros((), dtype=torch.long, device=device))
        self._n = 0

    @property
    def capacity(self) -> int:
        return self.stored.shape[0]

    def _after_load(self) -> None:
        self._n = int(self.n_active)

    def reset_state(self) -> None:
        """Forget every cell."""
        self.stored.zero_()
        self.n_active.zero_()
        self._n = 0

    def _check_input(self, x: Tensor, name: str) -> None:
        if x.device != self.stored.device:
            raise ValueError(f"{name} is on {x.device} but the cells are on {self.stored.device}; move one of them")
        check_floating(x, name)

    def _check_values(self, x: Tensor, name: str) -> None:
        """Values that are stored (:meth:`create`) must be finite."""
        check_finite(x, name)

    def forward(self, x: Tensor) -> Tensor:
        check_tensor(x, "x", ndim=2, last=self.n_inputs, dims=f"(B, {self.n_inputs})")
        self._check_input(x, "x")
        if self.stored.dtype not in (torch.float32, torch.float64):  # e.g. after .half(): refuse by name
            raise TypeError(f"the cells' dtype must be torch.float32 or torch.float64 (torch.cdist has no "
                            f"{self.stored.dtype} kernel), got {self.stored.dtype}")
        if x.dtype != self.stored.dtype:
            x = x.to(self.stored.dtype)
        return sensory_cell_activity(x, self.stored[: self._n], self.sigma)

    @torch.no_grad()
    def create(self, x: Tensor) -> int | list[int]:
        """Create cells storing ``x``: ``(D,)`` -> the new index; ``(B, D)`` -> a list of B indices."""
        check_tensor(x, "x", ndim=(1, 2), dims=f"({self.n_inputs},) or (B, {self.n_inputs})")
        if x.shape[-1] != self.n_inputs:
            raise ValueError(f"x must have {self.n_inputs} values per cell, got shape {tuple(x.shape)}")
        self._check_input(x, "x")
        self._check_values(x, "x")
        rows = x[None] if x.ndim == 1 else x
        first = self._n
        needed = first + rows.shape[0]
        if needed > self.capacity:
            cap = self.capacity
            while cap < needed:
                cap *= 2
            self._grow_buffers(cap)
        self.stored[first:needed] = rows.to(self.stored.dtype)
        self._n = needed
        self.n_active.fill_(needed)
        return first if x.ndim == 1 else list(range(first, needed))

    def extra_repr(self) -> str:
        return f"n_inputs={self.n_inputs}, sigma={self.sigma:g}, n_cells={self._n}, capacity={self.capacity}"


class ViewCells(SensoryCells):
    r"""View cells (VCs): each stores the magnitudes of the Gabor filter responses of one view.

    Args:
        n_features: D, the length of a view's Gabor feature vector
            (:class:`torchgf.vision.gabor.GaborFilterBank` gives ``n_filters * grid_h * grid_w``).
        sigma: the tuning width of eq. (1), in units of the Gabor magnitudes of the camera's
            8-bit image in [0, 1] (fixed gain). 0.001 puts eq. (1)'s half maximum
            (``sigma * sqrt(2 ln 2)``) at the median distance, 0.00125, from a stored view to the
            nearest view stored at another location in the office arena, so that the views of
            other places at the same heading fire below half (``scripts/gating_study.py ceilings``;
            at 0.003 they fired at about 0.9 and the place code's population vector averaged some
            220 cells).
        capacity: cells preallocated.
    """

    def __init__(self, n_features: int, sigma: float = 0.001, capacity: int = 64, *, device=None, dtype=None) -> None:
        super().__init__(check_size(n_features, "n_features", MAX_FEATURES), sigma, capacity, device=device, dtype=dtype)


class TactileCells(SensoryCells):
    r"""Tactile cells (TCs): each stores the eight infrared proximity values scaled to ``[0, 1]``
    (:func:`scale_proximity`).

    Args:
        sigma: the tuning width of eq. (1), in units of the scaled proximity; 0.005 is the width
            gating_light_dark runs (2 to 8 times wider did not make touch help localisation).
        n_sensors: the number of proximity sensors (8 on the Khepera).
        capacity: cells preallocated.
    """

    def __init__(self, sigma: float = 0.005, n_sensors: int = 8, capacity: int = 64, *, device=None, dtype=None) -> None:
        # the Khepera has 8; 1024 bounds the stored rows' width
        super().__init__(check_size(n_sensors, "n_sensors", 1024), sigma, capacity, device=device, dtype=dtype)

    def _check_values(self, x: Tensor, name: str) -> None:
        super()._check_values(x, name)
        if bool(((x < 0) | (x > 1)).any()):
            raise ValueError(f"{name} must hold proximity values scaled to [0, 1] (see scale_proximity), "
                             f"got values in [{float(x.min()):g}, {float(x.max()):g}]")
