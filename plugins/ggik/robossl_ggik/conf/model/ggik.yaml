# GGIK CVAE (dissertation sections 4.4-4.5, 4.7.2): three GNNs of one backbone family.
# mlp_hidden, node_types, output and coord_gain default to what the shipped models and every
# checkpoint saved before these keys were trained with; the paper experiments set them.
name: ggik.cvae
# egnn (E(3)-equivariant, the dissertation's) | mpnn | gat | gcn | sage (ablation, section 4.8.6)
backbone: egnn
hidden: 128            # width of node features and messages
mlp_hidden: null       # hidden width of the EGNN MLPs and the heads (null: hidden; the authors': 64 / 128)
num_layers: 5          # message-passing layers per GNN
node_types: authors    # authors (x, y base, the rest robot) | dissertation (base / joint / end effector, 4.3.3)
output: egnn           # decoder mean: egnn (final coordinates) | anchors (plus learnt anchor-vector combinations)
layout: ours           # ours (3-D coordinates, E(3)-equivariant) | authors (their lifting MLPs, output MLPs, heads)
coord_gain: 1.0e-3     # init gain of the EGNN coordinate weights phi_x
latent_dim: 16         # per-node latent size
num_components: 16     # Gaussian-mixture components of the prior per node
beta: 1.0e-3           # KL weight of the ELBO (Eq. 4.7); likelihood width sqrt(beta/(2 rec_gain)) = 7 mm
beta_start: null       # KL warm-up: beta rises log-linearly from beta_start to beta ...
beta_warmup_steps: 0   # ... over these optimiser steps (0 and null: constant beta)
kl_samples: 1          # posterior draws of the Monte Carlo KL (the authors' code: 128)
rec_gain: 10.0         # reconstruction weight of unknown nodes (anchors: 1)
lr: 3.0e-4             # AdamW
weight_decay: 0.01
lr_step_epochs: 60     # StepLR period (epochs) and factor
lr_gamma: 0.5
match_parameters: true # baselines: width matched to the EGNN's parameter count
pretrained: null       # start from shipped weights: panda | multi_robot (sizes must match)
