# @package _global_
# The dissertation's reacher experiment (section 3.9.2, Figs 3.8, 3.10, 3.11): as ssm/reacher,
# on the velocity-controlled reacher at 0.5 s per step (the UR10 took joint-velocity commands).
#   robossl -m experiment=ssm/reacher_velocity model.heteroscedastic=true,false seed=0,1,2
defaults:
  - ssm/reacher
  - override /simulator: ssm_reacher_velocity

# Section 3.8's settings for the structured model (ssm/reacher predates them).
dataset:
  batch_size: 32

model:
  hidden_size: 256
  weight_norm: true
  rnn_grad_clip: 0.5
