# @package _global_
# PRIVILEGED dense descriptors: experiment=photobot/dense's self-supervised pairs, plus pairs
# of two scenes of one random spec (other instances, rooms, tables, lighting, person's pose)
# matched by the simulator's object frames, and a saliency head learnt from the subject masks
# (robossl_photobot/dense/cross_instance.py). Named privileged wherever it is reported: the
# cross-instance truth is the simulator's, not the robot's. Never a Fig 6.7 preset.
#   robossl experiment=photobot/dense_privileged
#   robossl resume <run dir>                 # continue an interrupted run
defaults:
  - photobot/dense

dataset:
  cross_instance_pairs: 40

model:
  saliency_weight: 1.0
