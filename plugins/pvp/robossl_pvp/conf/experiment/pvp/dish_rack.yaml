# @package _global_
# Dish-rack loading at the dissertation's sizes (section 5.4): 128 PvP demonstrations at
# 128x128 with noise augmentation, ResNet18 (width 64) with a 5-mode GMM head, 30 placing
# rollouts and the CCG x TR ablation over 128 episodes per setting. Runs on a GPU.
#   robossl experiment=pvp/dish_rack
# Table 5.1 (head x noise augmentation x 3 seeds), then `robossl report` over the sweep dir:
#   robossl -m experiment=pvp/dish_rack model.head=gaussian,gmm dataset.noise=true,false seed=0,1,2
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: gpu
  - override /evaluators: [pvp_placing, pvp_collection]

dataset:
  num_demos: 128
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
    placing: {num_rollouts: 30}
    collection: {num_runs: 8, cycles_per_run: 16, contacts: [pad_pairs, objects_own, stiff_contact]}

monitor: val/loss
optimized_metric: eval/pvp.placing/success_rate
