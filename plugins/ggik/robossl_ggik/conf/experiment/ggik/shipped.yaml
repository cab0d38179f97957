# @package _global_
# The shipped CPU-trained models (package data, robossl_ggik/weights/), evaluated without
# training: Table 4.1 statistics on held-out problems beside random configurations, and the
# joint-limit share. `model.pretrained` names the shipped weights, so this runs from any
# directory and from a wheel install.
#   robossl experiment=ggik/shipped
#   robossl experiment=ggik/shipped model.pretrained=multi_robot \
#     "dataset.robots=[ur10,kuka,lwa4d,lwa4p,panda]"                  (Table 4.2 layout)
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: cpu
  - override /evaluators: [ggik_accuracy, ggik_joint_limits]

fit: false
optimized_metric: eval/accuracy/pos_err_mm_mean

dataset:
  robots: panda
  num_train: 1000        # unused without training; the evaluators read the held-out split
  num_val: 1000

model:                   # the shipped networks' size (docs/results/ggik_training.md)
  pretrained: panda      # or multi_robot
  hidden: 64
  num_layers: 4

evaluators:              # CPU-sized: 200 / 100 goals instead of the dissertation's 2,000 / 1,000
  accuracy: {num_problems: 200, max_graphs: 1024}
  joint_limits: {num_problems: 100, max_points: 3200, max_graphs: 1024}
