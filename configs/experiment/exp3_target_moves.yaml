# Pugach et al. 2019, exp3_target_moves. Defaults live in torchgf.experiments.exp3_target_moves.Config.
defaults:
  - exp3_target_moves_schema
  - _self_
