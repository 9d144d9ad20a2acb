"""The robots: kinematics from our URDFs (pytorch-kinematics, yourdfpy), imported on first use."""

from torchgf._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(__name__, {
    "jaco": "JacoArm", "jaco_planar": "PlanarJacoArm", "khepera": "Khepera", "urdf": "load_urdf URDFError",
})
