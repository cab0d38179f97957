# @package _global_
# Table 4.1's Panda model at the CPU budget (issue "GGIK speed", item 5): the paper
# experiment ggik/panda (the authors' widths, section 4.3.3's node types, the KL warm-up to
# beta = 1 with checkpoints chosen by the prior-sample error) trained for two hours of one
# CPU thread. Resumable: rerun with `ckpt=last` in the same run dir and `max_time` keeps
# counting the total (plugins/ggik/docs/training.md, "The two-hour Panda model").
#   OMP_NUM_THREADS=1 nice -n 10 robossl experiment=ggik/panda_cpu hydra.run.dir=outputs/ggik_train/panda_cpu
defaults:
  - ggik/panda
  - override /trainer: cpu
  - override /evaluators: [ggik_accuracy, ggik_multimodality, ggik_joint_limits]

dataset:
  num_train: 128000      # epochs of 500 batches (32k problems): two hours visit it about once
  num_val: 1000
  batch_size: 64         # more optimiser steps per CPU second than the paper's 128

model:
  lr: 1.0e-3             # the objective and decoder-output runs' rate
  lr_step_epochs: 4      # x0.5 every 4 epochs of 500 steps (the paper: every 60 of 4,000)
  beta_warmup_steps: 2000
  kl_samples: 16         # as the equal-compute objective runs that settled the objective

trainer:
  max_epochs: 360
  limit_train_batches: 500
  max_time: "00:02:00:00"
  log_every_n_steps: 25
  enable_progress_bar: false

evaluators:              # CPU-sized, as experiment=ggik/shipped
  ggik:
    accuracy: {num_problems: 200, max_graphs: 1024}
    multimodality: {num_problems: 100, scatter_samples: 320, max_graphs: 1024}
    joint_limits: {num_problems: 100, max_points: 3200, max_graphs: 1024}
