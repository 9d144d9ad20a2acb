"""The PyBullet worlds (imports pybullet on first use), one package per world, and what they share.

- :mod:`torchgf.sim.jaco`: the JACO arm with its skin before a fixed camera (one joint, the
  paper's protocol; or three, with skin on the upper arm, forearm and hand and an optional held tool);
- :mod:`torchgf.sim.khepera`: the Khepera in its arena;
- shared: :mod:`~torchgf.sim.camera` (the pinhole camera), :mod:`~torchgf.sim.image_sensor` (the
  sensor behind the lens), :mod:`~torchgf.sim.bullet_world` (a world's PyBullet life cycle) and
  :mod:`~torchgf.sim.recording` (recorded sensor streams).
"""

from torchgf._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(__name__, {
    "camera": "PinholeCamera FieldPeaks field_peaks_on_plane", "image_sensor": "ImageSensor", "khepera.exploration": "RandomExploration",
    "recording": "RecordingError check_recording", "jaco.skin": "Skin", "jaco.eit_skin": "EITSkin",
    "jaco.world": "JacoSkinWorld", "khepera.world": "KheperaWorld", "jaco.multi_joint_world": "MultiJointWorld",
})
