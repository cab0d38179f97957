# @package _global_
# The shipped five-robot model (package data, robossl_ggik/weights/multi_robot.ckpt),
# evaluated without training, Table 4.2's layout. The network is the shipped Panda model's
# (the authors' widths, section 4.3.3's node types), which it was trained from
# (experiment=ggik/multi_robot_cpu; plugins/ggik/docs/training.md).
#   robossl experiment=ggik/shipped_multi_robot
defaults:
  - ggik/shipped

dataset:
  robots: [ur10, kuka, lwa4d, lwa4p, panda]

model:
  pretrained: multi_robot
