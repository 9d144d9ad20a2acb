"""torchgf's neural Modules. Each behaves like a torch.nn layer: devices, dtypes, state_dict.

**Learning verbs.** Every learning rule that writes stored weights (here and in
:mod:`torchgf.models`) is named as torch names in-place ops, with a trailing underscore:

- ``learn_(...)``: one learning step on a batch, in place (``HebbianSynapses.learn_``,
  ``UnimodalCells.learn_``, ``MultimodalCells.learn_``, ``AllotheticPlaceCells.learn_``,
  ``GatingNetwork.learn_``, ``BodySchema.learn_``, ``MultiJointBodySchema.learn_``,
  ``SpatialLearningModel.learn_``);
- ``learn_sequence_(...)``: one step per row of a ``(T, ...)`` stream, in turn, bit for bit what
  T ``learn_`` calls do, the stream checked once at its entry (``HebbianSynapses``,
  ``AllotheticPlaceCells``, ``GatingNetwork``, ``SpatialLearningModel``);
- ``learn_from_(out, ...)``: ``SpatialLearningModel.learn_`` from a ``step`` output already computed.

``GoSignalSGD.step`` is a rule object's update applied to a layer, as ``torch.optim``'s. A step
(or a sequence) that would leave a non-finite weight is refused before any weight moves, with a
``FloatingPointError`` naming the rule and its learning rate (a non-finite input is named first,
with a ``ValueError``). The older names (``learn``, ``learning_step``, ``learn_from``,
``learn_sequence``, ``learn_rows_``) still work for one release and warn ``DeprecationWarning``.
"""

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
from torchgf.nn.boundary_cells import AllocentricTactileCells, BoundaryVectorCells  # noqa: E402
from torchgf.nn.gating import GatingNetwork, PlaceCodeReward  # noqa: E402
from torchgf.nn.hebbian import HebbianSynapses  # noqa: E402
from torchgf.nn.place_cells import AllotheticPlaceCells, IdiotheticPlaceCells  # noqa: E402
from torchgf.nn.sensory_cells import SensoryCells, TactileCells, ViewCells  # noqa: E402
from torchgf.nn.superior_colliculus import MultimodalCells, SuperiorColliculus, UnimodalCells  # noqa: E402

__all__ += [
    "AllocentricTactileCells",
    "AllotheticPlaceCells",
    "BoundaryVectorCells",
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
