# @package _global_
# Fig 5.8 (section 5.4.3): placing success against the number of demonstrations, PvP's own
# (noise-augmented, GMM head, as the dissertation ran it) against a scripted variable-path
# teacher's (the stand-in for kinesthetic teaching, robossl_pvp/kinesthetic.py). One run =
# one BC policy trained by the runner on dataset.num_demos demonstrations of dataset.source,
# scored by pvp.placing on held-out picks; the figure is a multirun over sizes, sources and
# seeds, read with `robossl report`:
#   robossl -m experiment=pvp/data_efficiency dataset.num_demos=8,16,32,64 \
#     dataset.source=pvp,kinesthetic seed=0,1,2
#   robossl report outputs/multirun/<stamp>
# CPU sizes (64x64, ResNet18 width 16, 8 rollouts); the dissertation's curve goes to 128
# demonstrations with 20-30 rollouts (GPU). Every demonstration trains: no validation.
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: cpu
  - override /evaluators: [pvp_placing]

simulator:
  image_size: 64

dataset:
  num_demos: 2
  source: pvp
  noise: true
  valid_fraction: 0.0
  batch_size: 16
  num_workers: 1

model:
  head: gmm
  width: 16
  hidden: [128, 128]
  lr: 1.0e-3

trainer:
  max_epochs: 30
  limit_val_batches: 0

evaluators:
  pvp:
    placing: {num_rollouts: 8, max_steps: 60, num_open: 5, max_pick_attempts: 4, target: plates}

monitor: null
optimized_metric: eval/pvp.placing/success_rate
