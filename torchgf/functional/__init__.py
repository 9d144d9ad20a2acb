"""The functional forms of torchgf's neural building blocks (pure functions over tensors)."""

from torchgf.functional.fields import (
    WinnerTakeAllResult,
    gaussian_field2d,
    gaussian_mask2d,
    mean_field_filter,
    winner_take_all,
)
from torchgf.functional.gain_field import (
    gain_field,
    gain_field_diagonal,
    gain_field_factored,
    gain_field_in_place_grad,
    gain_field_sparse,
    weight_rows,
)
from torchgf.functional.population import population_decode, population_encode

__all__ = [
    "WinnerTakeAllResult",
    "gain_field",
    "gain_field_diagonal",
    "gain_field_factored",
    "gain_field_in_place_grad",
    "gain_field_sparse",
    "gaussian_field2d",
    "gaussian_mask2d",
    "mean_field_filter",
    "population_decode",
    "population_encode",
    "weight_rows",
    "winner_take_all",
]
