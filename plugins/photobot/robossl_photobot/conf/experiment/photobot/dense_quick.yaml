# @package _global_
# Dense-descriptor training end to end at toy size (about a CPU minute): 3 scenes x 3 views,
# 10 steps of 2 pairs at 48 x 64 px. Real sizes: experiment=photobot/dense.
#   robossl experiment=photobot/dense_quick
defaults:
  - override /dataset: photobot_views
  - override /model: photobot_dense
  - override /trainer: cpu

dataset:
  num_scenes: 3
  views_per_scene: 3
  image_size: 48
  width: 64
  batch_size: 2
  batches_per_epoch: 5
  matches: 128
  val_scenes: 2

model:
  width: 8

trainer:
  max_steps: 10
  max_epochs: -1

threads: 1
monitor: null
optimized_metric: val/match_error_px
