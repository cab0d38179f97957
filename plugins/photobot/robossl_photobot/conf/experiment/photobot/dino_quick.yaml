# @package _global_
# DINO training end to end in about a CPU minute: 16 renders of 64 px, 40 steps of 8, then
# checkpoints/last.ckpt for dino_weights=<path>. Sizes of the tries: experiment=photobot/dino.
#   robossl experiment=photobot/dino_quick
defaults:
  - override /dataset: photobot_renders
  - override /model: photobot_dino
  - override /trainer: cpu

dataset:
  num_images: 16
  image_size: 64
  batch_size: 8
  val_images: 4

trainer:
  max_steps: 40
  max_epochs: -1

monitor: null
optimized_metric: val/loss
