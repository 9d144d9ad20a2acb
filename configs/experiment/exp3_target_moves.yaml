# Pugach et al. 2019, exp3_target_moves. Defaults: JacoSkinWorld and BodySchema signatures, then exp3_target_moves.Config.
defaults:
  - exp3_target_moves_schema
  - _self_
