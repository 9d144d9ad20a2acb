# Target-in-eye x eye-in-head -> target-in-head (Pouget & Sejnowski 1997), learned by a GainField.
# Defaults live in torchgf.experiments.frame_transform.Config; override here or on the command line.
defaults:
  - frame_transform_schema
  - _self_
