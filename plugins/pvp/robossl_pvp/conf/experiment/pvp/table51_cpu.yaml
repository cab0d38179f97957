# @package _global_
# Table 5.1 (section 5.4.2) at issue 20's CPU protocol: 2 datasets of 128 PvP demonstrations
# at 64x64 (one with and one without noise augmentation, each collected once: data_seed is
# fixed, so the three training seeds share it), deterministic vs GMM head, 3 seeds, 24
# held-out placing rollouts per model. ResNet18 at width 16, 30 epochs. On 2 shared cores
# this is many CPU-hours (collection ~2 x 170 episodes, 12 trainings, 288 rollouts); it was
# not run whole (plugins/pvp/docs/results.md says what was). The paper's sizes (128x128,
# width 64, 30 rollouts) are experiment=pvp/dish_rack on a GPU.
#   robossl -m experiment=pvp/table51_cpu model.head=gaussian,gmm dataset.noise=true,false seed=0,1,2 \
#       hydra/launcher=joblib hydra.launcher.n_jobs=3
#   robossl report outputs/multirun/<stamp> --metric eval/pvp.placing --sort model.head
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: cpu
  - override /evaluators: [pvp_placing]

simulator:
  image_size: 64

dataset:
  num_demos: 128
  noise: true
  data_seed: 0
  valid_fraction: 0.125
  batch_size: 32
  num_workers: 0

model:
  head: gmm
  width: 16
  hidden: [256, 256]
  lr: 1.0e-3

trainer:
  max_epochs: 30

evaluators:
  pvp:
    placing: {num_rollouts: 24, max_steps: 60, starts: heldout}

threads: 1
monitor: val/loss
optimized_metric: eval/pvp.placing/success_rate
