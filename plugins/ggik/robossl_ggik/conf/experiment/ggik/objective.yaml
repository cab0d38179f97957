# @package _global_
# Which training objective samples best (issue "Chapters 3-4 fidelity", item 1): one Panda
# model per objective at equal compute (the same optimiser steps, from scratch), checkpoints
# chosen by the error of decoded prior samples, the quantity Algorithm 1 uses. Run it once
# per objective (plugins/ggik/docs/training.md, "Objective at equal compute"):
#   robossl experiment=ggik/objective model.beta=1e-3
#   robossl experiment=ggik/objective model.beta=1 model.beta_start=1e-3 model.beta_warmup_steps=800
#   robossl experiment=ggik/objective model.beta=1
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: cpu
  - override /evaluators: [ggik_accuracy, ggik_multimodality]

dataset:
  robots: panda
  num_train: 20000
  num_val: 1000
  batch_size: 64

model:                   # the shipped models' size
  hidden: 64
  num_layers: 4
  lr: 1.0e-3
  lr_step_epochs: 100
  kl_samples: 16

trainer:
  max_epochs: 100
  max_steps: 1250        # equal compute for every objective: 4 epochs of 313 steps

monitor: val/prior_point_err
optimized_metric: eval/ggik.accuracy/pos_err_mm_mean

evaluators:              # CPU-sized: 200 / 100 goals instead of the dissertation's 2,000
  ggik:
    accuracy: {num_problems: 200, max_graphs: 1024}
    multimodality: {num_problems: 100, scatter_samples: 320, max_graphs: 1024}
