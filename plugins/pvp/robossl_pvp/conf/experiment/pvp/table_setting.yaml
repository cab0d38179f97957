# @package _global_
# Table setting at the dissertation's sizes (section 5.4, Fig 5.6b): a bowl onto a plate and
# a cup onto a coaster, both targets ("objects": each episode picks one of the two). 128 PvP
# demonstrations at 128x128 with noise augmentation, ResNet18 (width 64) with a 5-mode GMM
# head, 30 placing rollouts and the CCG x TR ablation over 128 episodes per setting. Runs on
# a GPU.
#   robossl experiment=pvp/table_setting
# Table 5.1's sweep on this scene (head x noise augmentation x 3 seeds), then `robossl report`:
#   robossl -m experiment=pvp/table_setting model.head=gaussian,gmm dataset.noise=true,false seed=0,1,2
defaults:
  - override /simulator: pvp_table_setting
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: gpu
  - override /evaluators: [pvp_placing, pvp_collection]

dataset:
  num_demos: 128
  target: objects
  noise: true
  batch_size: 32
  num_workers: 8

model:
  head: gmm
  width: 64

trainer:
  max_epochs: 100

evaluators:
  pvp:
    placing: {num_rollouts: 30, target: objects}
    collection: {num_runs: 8, cycles_per_run: 16, target: objects}

monitor: val/loss
optimized_metric: eval/pvp.placing/success_rate
