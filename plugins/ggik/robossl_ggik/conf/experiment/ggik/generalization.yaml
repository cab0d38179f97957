# @package _global_
# Table 4.3: GGIK trained on 4.096M problems, each of a new random 6- or 7-DOF robot
# (Algorithm 2), batches of 128 robots of mixed DOF; evaluated on the commercial robots it
# never saw (dissertation section 4.8.2). GPU-sized.
#   robossl experiment=ggik/generalization
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: default
  - override /evaluators: [ggik_generalization]

dataset:
  robots: random
  random_dof: [6, 7]
  num_train: 4096000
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
  beta_warmup_steps: 160000  # 5 epochs of 32,000 steps
  kl_samples: 128

monitor: val/prior_point_err

trainer:
  max_epochs: 360
  log_every_n_steps: 50
