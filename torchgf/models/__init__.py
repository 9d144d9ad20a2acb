"""The papers' models, composed of torchgf.nn modules. Their learning methods follow torchgf's
learning verbs (``learn_``, ``learn_sequence_``, ``learn_from_``; :mod:`torchgf.nn`)."""

from torchgf.models.body_schema import BodySchema, PeripersonalReading
from torchgf.models.multi_joint_body_schema import MultiJointBodySchema
from torchgf.models.peripersonal_readout import ReadoutSettings
from torchgf.models.seed_batch import SeedBatch
from torchgf.models.spatial_learning import TACTILE_CODINGS, SpatialLearningModel, StepOutput
from torchgf.models.tool_maps import HandFrameToolMap, PixelToolMap

__all__ = ["BodySchema", "HandFrameToolMap", "MultiJointBodySchema", "PeripersonalReading", "PixelToolMap", "ReadoutSettings",
           "SeedBatch", "SpatialLearningModel", "StepOutput", "TACTILE_CODINGS"]
