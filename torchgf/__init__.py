"""torchgf: brain-inspired PyTorch modules for multimodal spatial integration.

``import torchgf`` needs only torch. The subpackages:

- :mod:`torchgf.nn` and :mod:`torchgf.functional`: the neural building blocks (the gain-field
  layer, population codes, neural-field helpers, go-signal learning; superior-colliculus cells,
  place cells and the gating network);
- :mod:`torchgf.robots`: the JACO arm and the Khepera robot (kinematics from their URDFs);
- :mod:`torchgf.sim`: the PyBullet worlds, camera and skin (imports pybullet);
- :mod:`torchgf.vision`: colour segmentation and winner-take-all target localisation (kornia);
- :mod:`torchgf.models`: the papers' models composed of the modules (the body schema);
- :mod:`torchgf.experiments`: the Hydra experiments, run with the ``torchgf`` command;
- :mod:`torchgf.artifacts`: the artifact store (learned body schemas, checkpoints, caches saved
  with their key and content hash, verified on load).
"""

from torchgf import functional, nn

__version__ = "0.1.0"
__all__ = ["functional", "nn", "__version__"]
