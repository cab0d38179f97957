# @package _global_
# GGIK on the Panda: a small EGNN CVAE on 20k problems. Still clearly
# learning: sampled solutions land closer to the goal than random configurations, and the
# refinement table compares local-solver runs seeded by them and at random (Table 4.4).
# Measured figures and the beta trade-off: plugins/ggik/docs/training.md.
#   robossl experiment=ggik/quick
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: cpu
  - override /evaluators: [ggik_accuracy, ggik_refinement, ggik_joint_limits]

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
  max_epochs: 2          # 626 steps at any load: 6.8 CPU minutes in all (410 s; bash benchmarks/quick_times.sh ggik)

note: >-
  ggik/quick is sized to run in minutes, not to reproduce the dissertation: the paper-size
  run is experiment=ggik/panda (a GPU's hours); the shipped CPU-trained models and their
  numbers are in plugins/ggik/docs/results.md.

evaluators:              # CPU-sized: 200 / 100 / 100 goals instead of the dissertation's 2,000
  ggik:
    accuracy: {num_problems: 200, max_graphs: 1024}
    refinement: {num_problems: 100, max_graphs: 1024}
    joint_limits: {num_problems: 100, max_points: 3200, max_graphs: 1024}
