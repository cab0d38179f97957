# @package _global_
# Dense descriptors from the robot's own RGB-D views and arm poses (Dense Object Nets'
# pixelwise contrastive loss; no labels): 60 random scenes x 5 arm poses at 96 x 128 px
# (never a Fig 6.7 preset), view pairs of 4 per step. Measured sizes and times:
# plugins/photobot/docs/results.md, "Learned dense descriptors". The result is
# checkpoints/last.ckpt, read by the matchers' dense_weights=<path>.
#   robossl experiment=photobot/dense [trainer.max_steps=...]
#   robossl resume <run dir>                 # continue an interrupted run
defaults:
  - override /dataset: photobot_views
  - override /model: photobot_dense
  - override /trainer: cpu

trainer:
  max_steps: 700
  max_epochs: -1

threads: 1
# the final network is the result (the loss is logged on held-out scenes to watch)
monitor: null
optimized_metric: val/match_error_px
