# @package _global_
# Chapter 3 in a few CPU minutes: the structured SLV model on a small visual-pendulum set, then
# prediction (clean and corrupted, both weightings of one model), latent maps and a short MPC.
#   robossl experiment=ssm/quick
defaults:
  - override /simulator: pendulum
  - override /dataset: pendulum
  - override /model: structured
  - override /trainer: cpu
  - override /evaluators: [prediction, latent_map, mpc]

dataset:
  num_episodes: 96
  episode_length: 16
  batch_size: 16

model:
  window: 16
  lr: 1.0e-3
  calibration_batches: 4

trainer:
  max_epochs: 15
  max_time: "00:00:05:00"

evaluators:
  prediction:
    horizon: 12
    weightings: [heteroscedastic, homoscedastic]
  latent_map:
    horizon: 12
    max_batches: 2
  mpc:
    settings: [[1, 2], [2, 3]]
    trials: 2
    repeats: 1
    max_iters: 5
