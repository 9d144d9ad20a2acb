"""``PopulationCode``: Gaussian-tuned units encoding a scalar (a joint angle, a position)."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from torchgf._checks import MAX_CODE_UNITS, check_int, check_number, check_size
from torchgf.functional.population import population_decode, population_encode

_REAL_INTEGERS = (torch.int8, torch.int16, torch.int32, torch.int64, torch.uint8)


class PopulationCode(nn.Module):
    r"""Encodes values into ``n_units`` Gaussian-tuned units evenly spread over ``[low, high]``
    and decodes them back.

    Args:
        n_units: N, the number of units (the paper: 100 per motor angle); at least 3, the
            three units the peak decoding reads.
        low, high: the coded range, in the values' units (e.g. degrees), finite.
        sigma: tuning width in the same units; default one unit spacing, ``(high - low) / (N - 1)``.
        out_of_range: ``"clamp"`` (default) clamps values into ``[low, high]`` before encoding;
            ``"error"`` raises ``ValueError`` naming the offending value (NaN included).
        truncate: if given, units farther than ``truncate`` sigmas from the value are exactly 0
            (a sparse code for :class:`GainField`'s ``"sparse"`` mode); None: every unit.

    Shape:
        - encode / forward: ``()`` or a Python number -> ``(N,)``; ``(B,)`` -> ``(B, N)``;
          ``(B, D)`` -> ``(B, D, N)``.
        - decode: the reverse.

    Attributes:
        centers: buffer ``(N,)``, the units' preferred values.

    The ``state_dict`` also holds ``low``, ``high``, ``sigma`` and ``truncate`` (its extra state):
    loading a code saved for another range or width is refused by name, since the same
    activities would decode to other values.

    Examples:
        >>> code = PopulationCode(100, low=0.0, high=100.0)
        >>> code.decode(code(torch.tensor([42.3])))
        tensor([42.3000])
        >>> code(42.3).shape
        torch.Size([100])
    """

    def __init__(self, n_units: int = 100, low: float = 0.0, high: float = 1.0, sigma: float | None = None,
                 *, out_of_range: str = "clamp", truncate: float | None = None, device=None, dtype=None) -> None:
        super().__init__()
        check_int(n_units, "n_units")
        if n_units < 3:
            raise ValueError(f"n_units must be an int >= 3 (the peak decoding reads three units), got {n_units!r}")
        check_size(n_units, "n_units", MAX_CODE_UNITS)
        low, high = check_number(low, "low"), check_number(high, "high")
        if not high > low:
            raise ValueError(f"high must be > low, got low={low}, high={high}")
        if out_of_range not in ("clamp", "error"):
            raise ValueError(f"out_of_range must be 'clamp' or 'error', got {out_of_range!r}")
        self.n_units = n_units
        self.low = low
        self.high = high
        self.spacing = (self.high - self.low) / (self.n_units - 1)
        self.sigma = check_number(sigma, "sigma") if sigma is not None else self.spacing
        if not self.sigma > 0:
            raise ValueError(f"sigma must be > 0, got {sigma}")
        self.out_of_range = out_of_range
        if truncate is not None and not check_number(truncate, "truncate") > 0:
            raise ValueError(f"truncate must be > 0 sigmas or None, got {truncate}")
        self.truncate = None if truncate is None else float(truncate)
        self.register_buffer("centers", torch.linspace(self.low, self.high, self.n_units, device=device, dtype=dtype))

    def forward(self, values: Tensor | float) -> Tensor:
        return self.encode(values)

    def _same_device(self, t: Tensor, name: str) -> None:
        if isinstance(t, Tensor) and t.device != self.centers.device:
            raise ValueError(f"{name} is on {t.device} but the code's centers are on {self.centers.device}; move one of them")

    def encode(self, values: Tensor | float) -> Tensor:
        """``values`` (a number, ``()``, ``(B,)`` or ``(B, D)``) -> activities ``(*values.shape, N)``."""
        if isinstance(values, (int, float)) and not isinstance(values, bool):
            values = torch.tensor(float(values), dtype=self.centers.dtype, device=self.centers.device)
        if not isinstance(values, Tensor):
            raise TypeError(f"values must be a number or a torch.Tensor, got {type(values).__name__}")
        self._same_device(values, "values")
        if not (values.is_floating_point() or values.dtype in _REAL_INTEGERS):
            raise TypeError(f"values must be a real tensor, got dtype {values.dtype}")
        return population_encode(values.to(self.centers.dtype), self.centers, self.sigma, low=self.low,
                                 high=self.high, out_of_range=self.out_of_range, truncate=self.truncate)

    def decode(self, activity: Tensor, method: str = "peak") -> Tensor:
        """Activities ``(N,)``, ``(B, N)`` or ``(B, D, N)`` -> values ``activity.shape[:-1]``; NaN for
        a code with no activity (no unit above 0) or with a non-finite unit
        (:func:`~torchgf.functional.population.population_decode`)."""
        self._same_device(activity, "activity")
        return population_decode(activity, self.centers, method=method)

    def get_extra_state(self) -> dict:
        return {"low": self.low, "high": self.high, "sigma": self.sigma, "truncate": self.truncate}

    def set_extra_state(self, state: dict) -> None:
        ours = self.get_extra_state()
        if not isinstance(state, dict) or set(state) != set(ours):
            raise ValueError(f"PopulationCode: the state's extra entry must be a dict with keys {sorted(ours)}, got {state!r}")
        differ = [k for k in ours if not (state[k] == ours[k] or (state[k] is not None and ours[k] is not None
                                                                  and math.isclose(state[k], ours[k], rel_tol=1e-12)))]
        if differ:
            saved = ", ".join(f"{k}={state[k]}" for k in differ)
            here = ", ".join(f"{k}={ours[k]}" for k in differ)
            raise ValueError(f"PopulationCode: the state was saved for {saved}, this code has {here}; "
                             f"the same activities would decode to other values (build the code with the saved settings)")

    def extra_repr(self) -> str:
        return (f"n_units={self.n_units}, low={self.low}, high={self.high}, sigma={self.sigma:g}, "
                f"out_of_range={self.out_of_range!r}" + (f", truncate={self.truncate:g}" if self.truncate else ""))
