# @package _global_
# A tiny run for tests: `torchgf experiment=multi_joint debug=multi_joint`
experiment:
  model:
    units_by_depth: [30, 15, 8]
  n_events: 160
  eval_every: 80
  n_eval_poses: 2
  n_figure_poses: 1
  map_step_px: 40
