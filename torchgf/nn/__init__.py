"""torchgf's neural Modules. Each behaves like a torch.nn layer: devices, dtypes, state_dict."""

# Pugach et al. 2019: the gain-field (sigma-pi) layer and its neural-field helpers
from torchgf.nn.fields import GaussianField2d, GaussianMask2d, MeanFieldFilter, WinnerTakeAll
from torchgf.nn.gain_field import GainField
from torchgf.nn.learning import GoSignalSGD, go_signal_sgd_step
from torchgf.nn.population_code import PopulationCode

__all__ = [
    "GainField",
    "GaussianField2d",
    "GaussianMask2d",
    "GoSignalSGD",
    "MeanFieldFilter",
    "PopulationCode",
    "WinnerTakeAll",
    "go_signal_sgd_step",
]

# Strösslin et al. 2002: sensory cells, superior colliculus, place cells, the gating network
# (added below by the module that implements them)
from torchgf.nn.gating import GatingNetwork, PlaceCodeReward  # noqa: E402
from torchgf.nn.hebbian import HebbianSynapses  # noqa: E402
from torchgf.nn.place_cells import AllotheticPlaceCells, IdiotheticPlaceCells  # noqa: E402
from torchgf.nn.sensory_cells import SensoryCells, TactileCells, ViewCells  # noqa: E402
from torchgf.nn.superior_colliculus import MultimodalCells, SuperiorColliculus, UnimodalCells  # noqa: E402

__all__ += [
    "AllotheticPlaceCells",
    "GatingNetwork",
    "HebbianSynapses",
    "IdiotheticPlaceCells",
    "MultimodalCells",
    "PlaceCodeReward",
    "SensoryCells",
    "SuperiorColliculus",
    "TactileCells",
    "UnimodalCells",
    "ViewCells",
]
