# A body schema over three joints (issue 13): shoulder, elbow and wrist in the camera's plane, skin on
# the upper arm, the forearm and the hand. Defaults: the world and the model from their constructors
# (MultiJointWorld, MultiJointBodySchema, via hydra-zen builds), the rest in multi_joint.Config;
# `torchgf experiment=multi_joint --cfg job` shows every value.
defaults:
  - multi_joint_schema
  - _self_
