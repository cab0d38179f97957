# @package _global_
# The shipped CPU-trained models in data/ggik/, evaluated without training: Table 4.1
# statistics on held-out problems beside random configurations, and the joint-limit share.
#   robossl experiment=ggik/shipped                                   (from the repository root)
#   robossl experiment=ggik/shipped ckpt=data/ggik/multi_robot.ckpt \
#     "dataset.robots=[ur10,kuka,lwa4d,lwa4p,panda]"                  (Table 4.2 layout)
defaults:
  - override /dataset: ik_problems
  - override /model: ggik
  - override /trainer: cpu
  - override /evaluators: [accuracy_quick, joint_limits_quick]

fit: false
ckpt: data/ggik/panda.ckpt
optimized_metric: eval/accuracy/pos_err_mm_mean

dataset:
  robots: panda
  num_train: 1000        # unused without training; the evaluators read the held-out split
  num_val: 1000

model:                   # the shipped networks' size (docs/results/ggik_training.md)
  hidden: 64
  num_layers: 4
