# @package _global_
# Visual reacher (section 3.9.2; our dm_control stand-in for the UR10): 1024 trajectories of 15
# frames, z in R^10, a in R^4, 2-D control. Prediction with noise on image 2 and an obstruction
# on image 4 (Fig. 3.8), latent MPC over both joint angles (Fig. 3.10).
#   robossl -m experiment=ssm/reacher model.heteroscedastic=true,false seed=0,1,2
defaults:
  - override /simulator: ssm_reacher
  - override /dataset: ssm_reacher
  - override /model: ssm_structured
  - override /evaluators: [ssm_prediction, ssm_latent_map, ssm_mpc]

dataset:
  num_episodes: 1024
  episode_length: 15
  batch_size: 64

model:
  action_dim: 2
  dim_a: 4
  dim_z: 10
  window: 15

trainer:
  max_epochs: 100

evaluators:
  ssm:
    prediction:
      horizon: 11
    latent_map:
      horizon: 11
      angle_columns: [0, 1]    # shoulder, wrist: probed through cos/sin (the shoulder wraps)
    mpc:
      # clean-input control [0, 0], then Fig. 3.10's settings; Fig. 3.11's alternating protocol
      settings: [[0, 0], [1, 1], [1, 3], [2, 1], [2, 3], [3, 1], [3, 3]]
      alternate: [2, 2]
      goal_qpos: [0.5, -0.8]   # shoulder, wrist (rad)
      joint_columns: [0, 1]
