"""The robots: kinematics from our URDFs (pytorch-kinematics, yourdfpy), imported on first use."""

import importlib

_EXPORTS = {
    "JacoArm": "torchgf.robots.jaco",
    "load_urdf": "torchgf.robots.urdf",
    "URDFError": "torchgf.robots.urdf",
    "Khepera": "torchgf.robots.khepera",
}


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'torchgf.robots' has no attribute {name!r}")


__all__ = list(_EXPORTS)
