# @package _global_
# A tiny run for tests, in a simplified scene (the arena without its object, 12 snapshots per
# place instead of 24, short phases): `torchgf experiment=gating_light_dark debug=gating_light_dark`
experiment:
  world:
    object_size: [0.0, 0.0]
  views_per_place: 12
  explore_steps: 600
  learn_steps: 2500
  eval_steps: 200
  figure_steps: 200
  progress: false
