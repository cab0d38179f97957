# @package _global_
# GGIK on the Panda in a few CPU minutes: a small EGNN CVAE on 20k problems. Still clearly
# learning: sampled solutions land closer to the goal than random configurations, and the
# refinement table compares local-solver runs seeded by them and at random (Table 4.4).
# Measured figures and the beta trade-off: docs/results/ggik_training.md.
#   robossl experiment=ggik/quick
defaults:
  - override /dataset: ik_problems
  - override /model: ggik
  - override /trainer: cpu
  - override /evaluators: [accuracy_quick, refinement_quick, joint_limits_quick]

dataset:
  robots: panda
  num_train: 20000
  num_val: 1000
  batch_size: 64

model:
  hidden: 64
  num_layers: 3
  lr: 1.0e-3
  lr_step_epochs: 100

trainer:
  max_epochs: 2          # 626 steps: 3-6 minutes on 2 cores, a fixed amount of training at any load
