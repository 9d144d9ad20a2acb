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
