# @package _global_
# The shipped five-robot model (package data, robossl_ggik/weights/multi_robot.ckpt),
# evaluated without training, Table 4.2's layout. It was trained before the Panda model was
# re-trained at the authors' widths, so it keeps the earlier architecture (width 64, 4
# layers, the authors' node types; docs/results/ggik_training.md).
#   robossl experiment=ggik/shipped_multi_robot
defaults:
  - ggik/shipped

dataset:
  robots: [ur10, kuka, lwa4d, lwa4p, panda]

model:
  pretrained: multi_robot
  hidden: 64
  mlp_hidden: null
  num_layers: 4
  node_types: authors
