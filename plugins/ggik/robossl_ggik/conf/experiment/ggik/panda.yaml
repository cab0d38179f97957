# @package _global_
# Table 4.1, Panda row: one GGIK model for the Franka Panda, 512k problems inside the
# datasheet joint limits, 360 epochs at batch 128 (dissertation section 4.8.1). GPU-sized.
#   robossl experiment=ggik/panda
# Other robots of Table 4.1: dataset.robots=kuka (ur10, lwa4d, lwa4p).
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: default
  - override /evaluators: [ggik_accuracy, ggik_refinement, ggik_joint_limits, ggik_timing]

dataset:
  robots: panda
  joint_limits: true
  num_train: 512000
  num_val: 10000
  batch_size: 128

trainer:
  max_epochs: 360
  log_every_n_steps: 50

# The authors' architecture (their train.sh): nodes and messages 64 wide, MLPs with hidden
# layers of 128, 5 layers; node types as section 4.3.3 (plugins/ggik/docs/training.md).
# The objective measured to sample best at equal compute (plugins/ggik/docs/training.md,
# "Objective at equal compute"): a KL warm-up to beta = 1 over the first 5 epochs, the
# authors' 128-draw Monte Carlo KL, checkpoints chosen by the error of prior samples.
model:
  hidden: 64
  mlp_hidden: 128
  num_layers: 5
  node_types: dissertation
  output: egnn               # the decoder-output ablation's choice (plugins/ggik/docs/training.md)
  coord_gain: 1.0e-3
  beta: 1.0
  beta_start: 1.0e-3
  beta_warmup_steps: 20000   # 5 epochs of 4,000 steps (panda)
  kl_samples: 128

monitor: val/prior_point_err
