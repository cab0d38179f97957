# @package _global_
# The shipped CPU-trained models (package data, robossl_ggik/weights/), evaluated without
# training: Table 4.1 statistics on held-out problems beside random configurations, and the
# joint-limit share. `model.pretrained` names the shipped weights, so this runs from any
# directory and from a wheel install.
#   robossl experiment=ggik/shipped                  (the Panda model)
#   robossl experiment=ggik/shipped_multi_robot      (the five-robot model, Table 4.2 layout)
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: cpu
  - override /evaluators: [ggik_accuracy, ggik_joint_limits]

fit: false
optimized_metric: eval/ggik.accuracy/pos_err_mm_mean

dataset:
  robots: panda
  num_train: 1000        # unused without training; the evaluators read the held-out split
  num_val: 1000

model:                   # the shipped Panda network (plugins/ggik/docs/training.md): the authors' widths
  pretrained: panda
  hidden: 64
  mlp_hidden: 128
  num_layers: 5
  node_types: dissertation

evaluators:              # CPU-sized: 200 / 100 goals instead of the dissertation's 2,000 / 1,000
  ggik:
    accuracy: {num_problems: 200, max_graphs: 1024}
    joint_limits: {num_problems: 100, max_points: 3200, max_graphs: 1024}
