"""The robots: kinematics from our URDFs (pytorch-kinematics, yourdfpy), imported on first use."""

from torchgf._lazy import lazy_exports

_EXPORTS = {
    "JacoArm": "torchgf.robots.jaco",
    "load_urdf": "torchgf.robots.urdf",
    "URDFError": "torchgf.robots.urdf",
    "Khepera": "torchgf.robots.khepera",
    "PlanarJacoArm": "torchgf.robots.jaco_planar",
}


__getattr__ = lazy_exports("torchgf.robots", _EXPORTS)


__all__ = list(_EXPORTS)
