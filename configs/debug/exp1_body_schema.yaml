# @package _global_
# A tiny run for tests: `torchgf experiment=exp1_body_schema debug=exp1_body_schema`
experiment:
  learning:
    n_events: 400
    p_touch: 0.5
    eval_every: 100
    ungated_lrs: [0.01]
  map_step_px: 24
