# A held tool and the peripersonal space (issue 13): after the three-joint body schema is learned,
# the hand holds a stick; tool touches drive the grip taxel. Defaults: the world and the model as
# multi_joint's (MultiJointWorld, MultiJointBodySchema signatures), the rest in
# tool_use.Config; `torchgf experiment=tool_use --cfg job` shows every value.
# Variants: experiment.tool_maps=[shared], [separate] or both (the default).
defaults:
  - tool_use_schema
  - _self_
