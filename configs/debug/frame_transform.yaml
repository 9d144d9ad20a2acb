# @package _global_
# A tiny run for tests: `torchgf experiment=frame_transform debug=frame_transform`
experiment:
  n_retina: 15
  n_eye: 15
  n_head: 29
  n_train: 1024
  n_test: 256
  epochs: 8
  batch_size: 32
