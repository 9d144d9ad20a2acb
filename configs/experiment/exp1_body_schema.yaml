# Experiment 1 of Pugach et al. 2019: the body schema and its receptive fields (Figs. 6-8).
# Defaults: the world and the model from their constructors (JacoSkinWorld, BodySchema, via hydra-zen
# builds in jaco_setup), the rest in exp1_body_schema.Config; `torchgf --cfg job` shows every value.
defaults:
  - exp1_body_schema_schema
  - _self_
