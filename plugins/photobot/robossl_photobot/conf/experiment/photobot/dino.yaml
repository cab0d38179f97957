# @package _global_
# DINO-train the tiny ViT/8 on 600 studio renders at the evaluation resolution, 96 x 128 px:
# the recipe of plugins/photobot/docs/results.md's try F (700 steps of 16, lr 2e-4, no hue jitter),
# about 3.5 CPU min of training after the renders (20 min wall once, then cached). The result
# is checkpoints/last.ckpt, read by the correspondence evaluators' dino_weights=<path>.
#   robossl experiment=photobot/dino [model.hue=1.0 model.teacher_temp=0.02 ...]
defaults:
  - override /dataset: photobot_renders
  - override /model: photobot_dino
  - override /trainer: cpu

dataset:
  num_images: 600
  image_size: 96
  width: 128
  batch_size: 16

model:
  lr: 2.0e-4

trainer:
  max_steps: 700
  max_epochs: -1

# DINO's loss is no model-selection criterion (a collapsing teacher lowers it): the result is
# the final teacher, checkpoints/last.ckpt; val/loss is logged to watch, not to pick.
monitor: null
optimized_metric: val/loss
