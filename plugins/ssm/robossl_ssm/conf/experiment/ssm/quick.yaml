# @package _global_
# Chapter 3 in 4.8 CPU minutes (288 s; 58 min wall at load 12-20 on 2 cores, including the
# rollouts' generation: bash benchmarks/quick_times.sh ssm): the structured SLV model on a small visual-pendulum set, then
# prediction 4 -> 20 frames as Fig. 3.5 (clean and corrupted, both weightings of one model),
# latent maps and a short MPC. The network is section 3.8's (256-unit GRU, weight norm but on
# the GRU, transition gradients clipped at 0.5); batch, lr and KL warm-up are CPU choices.
#   robossl experiment=ssm/quick   (threads=auto: one thread on a 2-core machine, the fastest there)
defaults:
  - override /simulator: ssm_pendulum
  - override /dataset: ssm_pendulum
  - override /model: ssm_structured
  - override /trainer: cpu
  - override /evaluators: [ssm_prediction, ssm_latent_map, ssm_mpc]

dataset:
  num_episodes: 96
  episode_length: 24     # 4 conditioning + 20 predicted frames (Fig. 3.5)
  batch_size: 4          # many small steps train the conv VAE faster on CPU than few big ones

model:
  window: 8
  lr: 1.0e-3
  kl_warmup_steps: 200
  hidden_size: 256
  weight_norm: true
  rnn_grad_clip: 0.5

trainer:
  max_epochs: 30         # by epochs, not max_time: the same training at any machine load

note: >-
  ssm/quick is sized to run in minutes, not to reproduce the dissertation: the CPU-trained
  pendulum, reacher and pushing results, each with its command (experiment=ssm/pendulum,
  ssm/reacher, ssm/pushing), are in plugins/ssm/docs/results.md.

evaluators:
  ssm:
    prediction:
      horizon: 20
      weightings: [heteroscedastic, homoscedastic]
    latent_map:
      horizon: 20
      max_batches: 2
    mpc:
      settings: [[1, 2], [2, 3]]
      trials: 2
      repeats: 1
      max_iters: 5
