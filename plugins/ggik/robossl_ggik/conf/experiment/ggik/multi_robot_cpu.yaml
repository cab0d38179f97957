# @package _global_
# Table 4.2's five-robot model at the CPU budget (issue "GGIK speed", item 5): the paper
# experiment ggik/multi_robot (the authors' widths, section 4.3.3's node types, beta = 1,
# checkpoints chosen by the prior-sample error) trained for two hours of one CPU thread,
# started from the shipped Panda model of the same architecture. That model is past its KL
# warm-up, so beta is 1 from the first step. Resumable: rerun with `ckpt=last` in the same
# run dir and `max_time` keeps counting the total (plugins/ggik/docs/training.md).
#   OMP_NUM_THREADS=1 nice -n 10 robossl experiment=ggik/multi_robot_cpu hydra.run.dir=outputs/ggik_train/multi_robot_cpu
defaults:
  - ggik/multi_robot
  - override /trainer: cpu
  - override /evaluators: [ggik_accuracy, ggik_multimodality]

dataset:
  num_train: 160000      # 32k problems per robot; epochs of 500 batches
  num_val: 1000          # 200 per robot
  batch_size: 64         # as ggik/panda_cpu

model:
  pretrained: panda
  lr: 1.0e-3             # as ggik/panda_cpu
  lr_step_epochs: 4
  beta_start: null       # a constant beta = 1: the Panda weights start past the warm-up
  beta_warmup_steps: 0
  kl_samples: 16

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
