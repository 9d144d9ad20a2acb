# Strösslin et al. 2002: superior-colliculus cells and a learned visual/tactile gate on a Khepera.
# Defaults live in torchgf.experiments.gating_light_dark.Config; override here or on the command line.
defaults:
  - gating_light_dark_schema
  - _self_
