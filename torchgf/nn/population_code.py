"""``PopulationCode``: Gaussian-tuned units encoding a scalar (a joint angle, a position)."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from torchgf.functional.population import population_decode, population_encode


class PopulationCode(nn.Module):
    r"""Encodes values into ``n_units`` Gaussian-tuned units evenly spread over ``[low, high]``
    and decodes them back.

    Args:
        n_units: N, the number of units (the paper: 100 per motor angle).
        low, high: the coded range, in the values' units (e.g. degrees).
        sigma: tuning width in the same units; default one unit spacing, ``(high - low) / (N - 1)``.
        out_of_range: ``"clamp"`` (default) clamps values into ``[low, high]`` before encoding;
            ``"error"`` raises ``ValueError`` naming the offending value.
        truncate: if given, units farther than ``truncate`` sigmas from the value are exactly 0
            (a sparse code for :class:`GainField`'s ``"sparse"`` mode); None: every unit.

    Shape:
        - encode / forward: ``(B,)`` -> ``(B, N)``; ``(B, D)`` -> ``(B, D, N)``.
        - decode: the reverse.

    Attributes:
        centers: buffer ``(N,)``, the units' preferred values.

    Examples:
        >>> code = PopulationCode(100, low=0.0, high=100.0)
        >>> code.decode(code(torch.tensor([42.3])))
        tensor([42.3000])
    """

    def __init__(self, n_units: int = 100, low: float = 0.0, high: float = 1.0, sigma: float | None = None,
                 *, out_of_range: str = "clamp", truncate: float | None = None, device=None, dtype=None) -> None:
        super().__init__()
        if n_units < 3:
            raise ValueError(f"n_units must be >= 3, got {n_units}")
        if not high > low:
            raise ValueError(f"high must be > low, got low={low}, high={high}")
        if out_of_range not in ("clamp", "error"):
            raise ValueError(f"out_of_range must be 'clamp' or 'error', got {out_of_range!r}")
        self.n_units = int(n_units)
        self.low = float(low)
        self.high = float(high)
        self.spacing = (self.high - self.low) / (self.n_units - 1)
        self.sigma = float(sigma) if sigma is not None else self.spacing
        if not self.sigma > 0:
            raise ValueError(f"sigma must be > 0, got {sigma}")
        self.out_of_range = out_of_range
        if truncate is not None and not truncate > 0:
            raise ValueError(f"truncate must be > 0 sigmas or None, got {truncate}")
        self.truncate = None if truncate is None else float(truncate)
        self.register_buffer("centers", torch.linspace(self.low, self.high, self.n_units, device=device, dtype=dtype))

    def forward(self, values: Tensor) -> Tensor:
        return self.encode(values)

    def _same_device(self, t: Tensor, name: str) -> None:
        if isinstance(t, Tensor) and t.device != self.centers.device:
            raise ValueError(f"{name} is on {t.device} but the code's centers are on {self.centers.device}; move one of them")

    def encode(self, values: Tensor) -> Tensor:
        if not isinstance(values, Tensor):
            raise TypeError(f"values must be a torch.Tensor, got {type(values).__name__}")
        self._same_device(values, "values")
        if not (values.is_floating_point() or values.dtype in (torch.int32, torch.int64, torch.int16, torch.int8, torch.uint8)):
            raise TypeError(f"values must be a real tensor, got dtype {values.dtype}")
        return population_encode(values.to(self.centers.dtype), self.centers, self.sigma, low=self.low,
                                 high=self.high, out_of_range=self.out_of_range, truncate=self.truncate)

    def decode(self, activity: Tensor, method: str = "peak") -> Tensor:
        self._same_device(activity, "activity")
        return population_decode(activity, self.centers, method=method)

    def extra_repr(self) -> str:
        return (f"n_units={self.n_units}, low={self.low}, high={self.high}, sigma={self.sigma:g}, "
                f"out_of_range={self.out_of_range!r}" + (f", truncate={self.truncate:g}" if self.truncate else ""))
