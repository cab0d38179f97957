# @package _global_
# Issue 20 section 2c: a BC policy trained on 2 noise-free demonstrations must replay them
# from their own start states (evaluators.pvp.placing.starts=train), and the demonstrations'
# recorded actions must themselves place open loop (pvp.replay). Minutes on one CPU core:
#   robossl experiment=pvp/learning_check
# The deterministic (Gaussian) head at 32x32: scripts/fit_check.py measured that it fits two
# demonstrations to 0.044 cm per step in 800 Adam steps, the GMM head only to 0.23 cm, and
# a closed-loop replay needs errors far below 1.5 cm over ~17 steps.
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: cpu
  - override /evaluators: [pvp_replay, pvp_placing]

simulator:
  image_size: 32

dataset:
  num_demos: 2
  noise: false
  data_seed: 0
  valid_fraction: 0.0
  batch_size: 16
  num_workers: 0

model:
  head: gaussian
  width: 8
  hidden: [128, 128]
  lr: 1.0e-3

trainer:
  max_epochs: 600
  limit_val_batches: 0

evaluators:
  pvp:
    replay: {num_demos: 2}
    placing: {num_rollouts: 2, max_steps: 60, starts: train}

threads: 1
monitor: null
optimized_metric: eval/pvp.placing/success_rate
