# Target-in-eye x eye-in-head -> target-in-head (Pouget & Sejnowski 1997), learned by a GainField.
# The defaults are the constructors' (GainField, PopulationCode, torch.optim.SGD) and the fields of
# torchgf.experiments.frame_transform.Config; this file holds only what the experiment changes.
defaults:
  - frame_transform_schema
  - _self_

optimizer:
  # plain SGD on a mean squared error averaged over 81 output units needs a large step: at SGD's
  # default 1e-3 the debug run's median decoding error stays at its value before learning (45 deg)
  lr: 2.0
