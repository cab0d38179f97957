# @package _global_
# Issue 20 section 2c: a BC policy trained on 2 noise-free demonstrations must replay them
# from their own start states (evaluators.placing.starts=train), and the demonstrations'
# recorded actions must themselves place open loop (pvp.replay). Minutes on one CPU core:
#   robossl experiment=pvp/learning_check
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: cpu
  - override /evaluators: [pvp_replay, pvp_placing]

simulator:
  image_size: 64

dataset:
  num_demos: 2
  noise: false
  data_seed: 0
  valid_fraction: 0.0
  batch_size: 16
  num_workers: 0

model:
  head: gmm
  width: 8
  hidden: [128, 128]
  lr: 1.0e-3

trainer:
  max_epochs: 150
  limit_val_batches: 0

evaluators:
  replay: {num_demos: 2}
  placing: {num_rollouts: 2, max_steps: 60, starts: train}

threads: 1
monitor: null
optimized_metric: eval/placing/success_rate
