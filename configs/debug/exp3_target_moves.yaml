# @package _global_
experiment:
  learning:
    n_events: 400
    p_touch: 0.5
    eval_every: 200
  steps: 6
