# @package _global_
# PRIVILEGED dense descriptors: experiment=photobot/dense's self-supervised pairs, plus pairs
# of two scenes of one random spec (other instances, rooms, tables, lighting, person's pose)
# matched by the simulator's object frames (robossl_photobot/dense/cross_instance.py). Named
# privileged wherever it is reported: the cross-instance truth is the simulator's, not the
# robot's. Never a Fig 6.7 preset. Score the result as matcher `dense_privileged`.
#   robossl experiment=photobot/dense_privileged
#   robossl experiment=photobot/dense_privileged model.saliency_weight=1   # + a saliency head
#   robossl resume <run dir>                 # continue an interrupted run
# The saliency head (learnt from the simulator's subject masks; the matcher then keeps
# salient pairs only) is off: on the pairs it was chosen on (seed 0) it left 13 of 24
# photos unmoved and improved 6, against 16 without it (plugins/photobot/docs/results.md).
defaults:
  - photobot/dense

dataset:
  cross_instance_pairs: 40
