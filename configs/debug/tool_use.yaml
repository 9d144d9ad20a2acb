# @package _global_
# A tiny run for tests: `torchgf experiment=tool_use debug=tool_use`
experiment:
  n_events: 200
  n_tool_touches: 20
  n_bare_touches: 10
  eval_every: 10
  n_eval_poses: 2
  cache_dir: null
