"""The PyBullet worlds (imports pybullet on first use): the JACO arm with its skin before a fixed
camera (one joint, the paper's protocol; or three, with skin on the upper arm, forearm and hand and
an optional held tool), and the Khepera in its arena."""

from torchgf._lazy import lazy_exports

_EXPORTS = {
    "PinholeCamera": "torchgf.sim.camera",
    "ImageSensor": "torchgf.sim.image_sensor",
    "RandomExploration": "torchgf.sim.exploration",
    "RecordingError": "torchgf.sim.recording",
    "Skin": "torchgf.sim.skin",
    "EITSkin": "torchgf.sim.eit_skin",
    "JacoSkinWorld": "torchgf.sim.jaco_world",
    "KheperaWorld": "torchgf.sim.khepera_world",
    "MultiJointWorld": "torchgf.sim.multi_joint_world",
}


__getattr__ = lazy_exports("torchgf.sim", _EXPORTS)


__all__ = list(_EXPORTS)
