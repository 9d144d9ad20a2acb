"""The functional forms of torchgf's neural building blocks (pure functions over tensors)."""

from torchgf.functional.fields import (
    WinnerTakeAllResult,
    contour_segments,
    distance_to_contour,
    gaussian_field2d,
    gaussian_mask2d,
    half_maximum_region,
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
from torchgf.functional.decoding import nearest_neighbour_decode
from torchgf.functional.learning import go_signal_delta
from torchgf.functional.population import population_decode, population_encode

# Strösslin et al. 2002: eqs. (1)-(6) and the read-outs of a place code
from torchgf.functional.boundary_cells import (  # noqa: E402
    allocentric_transform_weights,
    contact_distance,
    egocentric_boundary_code,
    head_direction_code,
    preferred_directions,
    von_mises_tuning,
)
from torchgf.functional.gating import (  # noqa: E402
    calibrated_reward_constants,
    gating_inputs,
    gating_reward,
    path_integration_agreement,
)
from torchgf.functional.hebbian import (  # noqa: E402
    hebbian_update,
    reward_modulated_hebbian_update,
    synaptic_weighted_mean,
    weighted_mean_rate,
)
from torchgf.functional.place_cells import (  # noqa: E402
    allothetic_place_rate,
    idiothetic_place_rate,
    place_code_moments,
    place_code_readout,
    place_code_spread,
    population_activity,
    population_vector,
)
from torchgf.functional.sensory_cells import scale_proximity, sensory_cell_activity  # noqa: E402
from torchgf.functional.superior_colliculus import multimodal_rate  # noqa: E402

__all__ = [
    "WinnerTakeAllResult",
    "contour_segments",
    "distance_to_contour",
    "gain_field",
    "gain_field_diagonal",
    "gain_field_factored",
    "gain_field_in_place_grad",
    "gain_field_sparse",
    "gaussian_field2d",
    "gaussian_mask2d",
    "go_signal_delta",
    "half_maximum_region",
    "mean_field_filter",
    "nearest_neighbour_decode",
    "population_decode",
    "population_encode",
    "weight_rows",
    "winner_take_all",
]

__all__ += [
    "allocentric_transform_weights",
    "allothetic_place_rate",
    "calibrated_reward_constants",
    "contact_distance",
    "egocentric_boundary_code",
    "gating_inputs",
    "gating_reward",
    "head_direction_code",
    "hebbian_update",
    "idiothetic_place_rate",
    "multimodal_rate",
    "path_integration_agreement",
    "place_code_moments",
    "place_code_readout",
    "place_code_spread",
    "population_activity",
    "population_vector",
    "preferred_directions",
    "reward_modulated_hebbian_update",
    "scale_proximity",
    "sensory_cell_activity",
    "synaptic_weighted_mean",
    "von_mises_tuning",
    "weighted_mean_rate",
]
