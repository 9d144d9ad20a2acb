"""The JACO worlds of Pugach et al. 2019 in PyBullet (imports pybullet on first use): the arm with
its skin before a fixed camera, moved by the paper's one-joint protocol
(:class:`~torchgf.sim.jaco.world.JacoSkinWorld`) or by three planar joints with skin on the upper
arm, forearm and hand and a stick the hand can hold
(:class:`~torchgf.sim.jaco.multi_joint_world.MultiJointWorld`); their skins (taxels, or the EIT
sheet), their ground truth, and what they return."""

from torchgf._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(__name__, {
    "world": "JacoSkinWorld", "multi_joint_world": "MultiJointWorld", "held_tool": "HeldTool",
    "ground_truth": "JacoGroundTruth", "skin": "Skin", "eit_skin": "EITSkin EITReading",
    "readings": "Observation SkinDistance Touch TouchEvent",
})
