# Experiment 1 of Pugach et al. 2019: the body schema and its receptive fields (Figs. 6-8).
# Defaults live in torchgf.experiments.exp1_body_schema.Config (and jaco_protocol's settings).
defaults:
  - exp1_body_schema_schema
  - _self_
