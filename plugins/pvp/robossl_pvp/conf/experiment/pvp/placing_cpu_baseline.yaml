# @package _global_
# The baseline of experiment=pvp/placing_cpu: the time-indexed mean of the same training
# demonstrations' actions, no vision (robossl_pvp/baselines.py), scored by the same
# evaluator on the same held-out picks (same seed). One epoch: nothing is learned by gradient.
#   robossl experiment=pvp/placing_cpu_baseline seed=0
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_mean_trajectory
  - override /trainer: cpu
  - override /evaluators: [pvp_placing]

simulator:
  image_size: 64

dataset:
  num_demos: 128
  planner: point_cloud
  noise: true
  data_seed: 0
  valid_fraction: 0.125
  batch_size: 32
  num_workers: 1

trainer:
  max_epochs: 1

evaluators:
  pvp:
    placing: {num_rollouts: 24, max_steps: 60, starts: heldout}

threads: 1
monitor: val/loss
optimized_metric: eval/pvp.placing/success_rate
