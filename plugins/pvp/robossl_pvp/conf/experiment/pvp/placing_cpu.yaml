# @package _global_
# Issue 20 section 2's goal at a CPU size: the GMM policy trained on noise-augmented PvP
# demonstrations at 64x64, their grasps planned on the scene camera's point cloud, scored on
# held-out dish-rack starts (picks no demonstration started from, picked the same way). Its baseline without vision is experiment=pvp/placing_cpu_baseline, which
# reads the same demonstrations and scores on the same picks (same seed):
#   robossl experiment=pvp/placing_cpu seed=0
#   robossl experiment=pvp/placing_cpu_baseline seed=0
# and its ceiling, an oracle that replays each start's own retrieval reversed:
#   robossl experiment=pvp/placing_cpu_baseline model=pvp_reversal_oracle fit=false seed=0
# The same model from the training demonstrations' own starts (does it replay its data?):
#   robossl experiment=pvp/placing_cpu evaluators.pvp.placing.starts=train ckpt=<run>/checkpoints/best.ckpt
defaults:
  - override /simulator: pvp_dish_rack
  - override /dataset: pvp_demos
  - override /model: pvp_bc
  - override /trainer: cpu
  - override /evaluators: [pvp_placing]

simulator:
  image_size: 64

dataset:
  num_demos: 128    # Table 5.1's size
  planner: point_cloud  # grasps from the scene camera, as PvP's Contact-GraspNet (mesh: an oracle)
  noise: true
  data_seed: 0
  valid_fraction: 0.125
  batch_size: 32
  num_workers: 1

model:
  head: gmm
  width: 16
  hidden: [256, 256]
  lr: 1.0e-3

trainer:
  max_epochs: 150   # ~7,600 Adam steps at 128 demos (40 under-fit); 21 min on one thread here

evaluators:
  pvp:
    placing: {num_rollouts: 24, max_steps: 60, starts: heldout}

threads: 1
monitor: val/loss
optimized_metric: eval/pvp.placing/success_rate
