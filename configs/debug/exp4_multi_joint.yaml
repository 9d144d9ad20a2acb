# @package _global_
# A tiny run for tests: `torchgf experiment=exp4_multi_joint debug=exp4_multi_joint`
experiment:
  n_events: 300
  eval_every: 100
  n_eval_poses: 3
  n_figure_poses: 2
  map_step_px: 24
