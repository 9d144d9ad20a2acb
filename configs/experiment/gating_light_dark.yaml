# Strösslin et al. 2002: superior-colliculus cells and a learned visual/tactile gate on a Khepera.
# Defaults live in the constructors' signatures (world, camera sensor, exploration, model); the
# overrides here are the experiment's own choices (reasons in the experiment module's docstring).
defaults:
  - gating_light_dark_schema
  - _self_
model:
  gain_control: false   # the camera's fixed gain is the faithful sensor (the gain-control hack goes)
  view_sigma: 0.003     # the model's 0.0073 for gain-controlled images x their mean lit brightness 0.41
