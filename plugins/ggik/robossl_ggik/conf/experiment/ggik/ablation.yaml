# @package _global_
# Table 4.5: the backbone ablation (dissertation section 4.8.6). The same CVAE and data with
# the EGNN replaced by MPNN, GAT, GCN or GraphSAGE layers from torch-geometric, each at the
# width whose parameter count is closest to the EGNN's (model.match_parameters). The data are
# the five commercial robots at the individual-robot size (512k problems). Run as a sweep:
#   robossl -m experiment=ggik/ablation model.backbone=egnn,mpnn,gat,gcn,sage
# then `robossl report outputs/multirun/<stamp>` tabulates val/loss (the negative ELBO).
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

model:
  backbone: egnn
  match_parameters: true

trainer:
  max_epochs: 360
  log_every_n_steps: 50
