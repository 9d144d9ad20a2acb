# A body schema over three joints (issue 13): shoulder, elbow and wrist in the camera's plane, skin on
# the upper arm, the forearm and the hand. Defaults: the world and the model from their constructors
# (MultiJointWorld, MultiJointBodySchema, via hydra-zen builds), the rest in exp4_multi_joint.Config;
# `torchgf experiment=exp4_multi_joint --cfg job` shows every value.
defaults:
  - exp4_multi_joint_schema
  - _self_
