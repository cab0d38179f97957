# @package _global_
# Figure 4.8: GGIK for the Panda trained on 512k configurations inside the manufacturer's
# joint limits; its samples should (almost always) respect the limits (section 4.8.7).
#   robossl experiment=ggik/joint_limits
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: default
  - override /evaluators: [ggik_joint_limits, ggik_accuracy]

dataset:
  robots: panda
  joint_limits: true
  num_train: 512000
  num_val: 10000
  batch_size: 128

# The authors' architecture (their train.sh): nodes and messages 64 wide, MLPs with hidden
# layers of 128, 5 layers; node types as section 4.3.3 (plugins/ggik/docs/training.md).
model:
  hidden: 64
  mlp_hidden: 128
  num_layers: 5
  node_types: dissertation
  beta: 1.0                  # the settled objective, as experiment=ggik/panda
  beta_start: 1.0e-3
  beta_warmup_steps: 20000  # 5 epochs of 4,000 steps
  kl_samples: 128

monitor: val/prior_point_err

trainer:
  max_epochs: 360
  log_every_n_steps: 50
