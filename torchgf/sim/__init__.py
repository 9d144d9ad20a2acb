"""The PyBullet worlds (imports pybullet on first use): the JACO arm with its skin before a fixed
camera (one joint, the paper's protocol; or three, with skin on the upper arm, forearm and hand and
an optional held tool), and the Khepera in its arena."""

from torchgf._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(__name__, {
    "camera": "PinholeCamera", "image_sensor": "ImageSensor", "exploration": "RandomExploration",
    "recording": "RecordingError check_recording", "skin": "Skin", "eit_skin": "EITSkin",
    "jaco_world": "JacoSkinWorld", "khepera_world": "KheperaWorld", "multi_joint_world": "MultiJointWorld",
})
