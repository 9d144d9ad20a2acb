"""The PyBullet worlds (imports pybullet on first use): the JACO arm with its skin before a fixed
camera, and the Khepera in its arena."""

import importlib

_EXPORTS = {
    "PinholeCamera": "torchgf.sim.camera",
    "ImageSensor": "torchgf.sim.image_sensor",
    "RandomExploration": "torchgf.sim.exploration",
    "RecordingError": "torchgf.sim.recording",
    "Skin": "torchgf.sim.skin",
    "JacoSkinWorld": "torchgf.sim.jaco_world",
    "KheperaWorld": "torchgf.sim.khepera_world",
}


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'torchgf.sim' has no attribute {name!r}")


__all__ = list(_EXPORTS)
