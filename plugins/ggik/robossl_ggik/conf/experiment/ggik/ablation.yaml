# @package _global_
# Table 4.5: the backbone ablation (dissertation section 4.8.6). The same CVAE and data with
# the EGNN replaced by MPNN, GAT, GCN or GraphSAGE layers from torch-geometric, each at the
# width whose parameter count is closest to the EGNN's (model.match_parameters). The data are
# the five commercial robots at the individual-robot size (512k problems). Run as a sweep:
#   robossl -m experiment=ggik/ablation model.backbone=egnn,mpnn,gat,gcn,sage
# then `robossl report outputs/multirun/<stamp> --metric val/elbo_nats` tabulates the test
# ELBO in nats at beta = 1 (likelihood width sqrt(1 / (2 rec_gain)) = 0.224 m off the
# anchors, GGIK.elbo), beside the accuracy evaluator's columns.
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: default
  - override /evaluators: [ggik_accuracy]

dataset:
  robots: [ur10, kuka, lwa4d, lwa4p, panda]
  num_train: 512000
  num_val: 10000
  batch_size: 128

# The EGNN at the authors' architecture (their train.sh): nodes and messages 64 wide, MLPs
# with hidden layers of 128, 5 layers, node types as section 4.3.3; each baseline is matched
# to its parameter count (plugins/ggik/docs/training.md).
model:
  backbone: egnn
  match_parameters: true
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
