# Pugach et al. 2019, exp2_arm_moves. Defaults: JacoSkinWorld and BodySchema signatures, then exp2_arm_moves.Config.
defaults:
  - exp2_arm_moves_schema
  - _self_
