# A held tool and the peripersonal space (issue 13): after the three-joint body schema is learned,
# the hand holds a stick; tool touches drive the grip taxel. Defaults: the world and the model as
# exp4_multi_joint's (MultiJointWorld, MultiJointBodySchema signatures), the rest in
# exp5_tool_use.Config; `torchgf experiment=exp5_tool_use --cfg job` shows every value.
# Variants: experiment.tool_maps=[shared], [separate] or both (the default).
defaults:
  - exp5_tool_use_schema
  - _self_
