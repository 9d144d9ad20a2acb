# @package _global_
# A tiny run for tests: short phases, 12 snapshots per place instead of 24, and the textured arena
# without its object, where vision localises in good light, so that the run shows what the fixed-
# gain camera does in the dark: `torchgf experiment=gating_light_dark debug=gating_light_dark`
experiment:
  world:
    scene: textured
    object_size: [0.0, 0.0]
  views_per_place: 12
  explore_steps: 600
  learn_steps: 2500
  eval_steps: 200
  figure_steps: 200
  progress: false
