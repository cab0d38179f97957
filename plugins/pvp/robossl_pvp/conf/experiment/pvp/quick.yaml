# @package _global_
# Chapter 5 on CPU in about 3 CPU minutes (bash benchmarks/quick_times.sh pvp): the robot
# collects a handful of placing demonstrations by PvP at 64x64, a small BC policy (ResNet18 at
# width 16) trains on them for a few epochs, then places grasped plates from clearance poses
# and the collection cycle runs a small CCG x TR ablation. Sized to finish, not to place well:
# plugins/pvp/docs/results.md has the measured numbers.
#   robossl experiment=pvp/quick
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: cpu
  - override /evaluators: [pvp_placing, pvp_collection]

simulator:
  image_size: 64

dataset:
  num_demos: 8
  noise: true
  batch_size: 16
  num_workers: 2

model:
  head: gmm
  width: 16
  hidden: [128, 128]
  lr: 1.0e-3

trainer:
  max_epochs: 5

evaluators:
  pvp:
    placing: {num_rollouts: 4, max_steps: 40}
    collection: {num_runs: 1, cycles_per_run: 2, num_workers: 0}

note: >-
  pvp/quick is sized to run, not to place well or reproduce the dissertation: the paper-size
  runs are experiment=pvp/dish_rack and pvp/table_setting (GPU); the CPU-size numbers and
  their commands are in plugins/pvp/docs/results.md.

monitor: val/loss
optimized_metric: eval/pvp.placing/success_rate
