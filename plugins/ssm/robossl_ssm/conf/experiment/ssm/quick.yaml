# @package _global_
# Chapter 3 in a few CPU minutes: the structured SLV model on a small visual-pendulum set, then
# prediction (clean and corrupted, both weightings of one model), latent maps and a short MPC.
#   robossl experiment=ssm/quick   (threads=auto: one thread on a 2-core machine, the fastest there)
defaults:
  - override /simulator: ssm_pendulum
  - override /dataset: ssm_pendulum
  - override /model: ssm_structured
  - override /trainer: cpu
  - override /evaluators: [ssm_prediction, ssm_latent_map, ssm_mpc]

dataset:
  num_episodes: 96
  episode_length: 16
  batch_size: 4          # many small steps train the conv VAE faster on CPU than few big ones

model:
  window: 8
  lr: 1.0e-3
  kl_warmup_steps: 200
  calibration_batches: 16

trainer:
  max_epochs: 30
  max_time: "00:00:08:00"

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
