# @package _global_
# Visual pendulum (section 3.9.1) at the dissertation's sizes: 2048 trajectories of 32 frames,
# windows of 16, z in R^3, a in R^2, K = 15, Adam 3e-4, and section 3.8's training settings:
# batch 32, a 256-unit GRU, weight norm on every layer but the GRU, the transition network's
# gradient norm clipped at 0.5. (The authors' pendulum script differs: batch 64, a 128-unit
# LSTM, no weight norm, every network clipped at 0.5, weight decay 1e-5; we follow the
# dissertation's text.) The dissertation does not give an epoch count; 100 epochs is our
# choice. Compare the weightings by a sweep,
#   robossl -m experiment=ssm/pendulum model.heteroscedastic=true,false seed=0,1,2
# (training is identical for both: the weighting acts at inference, eq. 3.20), or cheaper, one
# model evaluated both ways with evaluators.ssm.prediction.weightings=[heteroscedastic,homoscedastic].
defaults:
  - override /simulator: ssm_pendulum
  - override /dataset: ssm_pendulum
  - override /model: ssm_structured
  - override /evaluators: [ssm_prediction, ssm_latent_map, ssm_mpc]

dataset:
  num_episodes: 2048
  episode_length: 32
  batch_size: 32

model:
  action_dim: 1
  dim_a: 2
  dim_z: 3
  window: 16
  hidden_size: 256
  weight_norm: true
  rnn_grad_clip: 0.5

trainer:
  max_epochs: 100

evaluators:
  ssm:
    prediction:
      num_condition: 4
      horizon: 20        # predict z_5..z_24 from x_1..x_4 (section 3.9.1)
