# Strösslin et al. 2002: superior-colliculus cells and a learned visual/tactile gate on a Khepera.
# Defaults live in the constructors' signatures (world, camera sensor, exploration, model); the
# experiment overrides none of them.
defaults:
  - gating_light_dark_schema
  - _self_
