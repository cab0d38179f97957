# @package _global_
# Simulated planar pushing (section 3.10): the multimodal SLV model on 4800 trajectories of 16
# frames (4,320 train / 480 held out), batch 32; condition on 4 frames, predict 11 (Table 3.1),
# regress the plate position from filtered and predicted latents (Table 3.3). The comparison of
# Table 3.1 is a sweep over modality sets and seeds:
#   robossl -m experiment=ssm/pushing model.modalities=V,VP,VH,VHP,VHP-C seed=0,1,2
#   robossl report outputs/multirun/<stamp>
defaults:
  - override /simulator: ssm_pushing
  - override /dataset: ssm_pushing
  - override /model: ssm_multimodal
  - override /evaluators: [ssm_prediction, ssm_regression]

dataset:
  num_episodes: 4800
  episode_length: 16
  batch_size: 32

model:
  modalities: VHP
  action_dim: 2
  dim_z: 16
  # Both scales bring the windows to order one, as the authors' 1/100 did for their sensor
  # (tens to hundreds of N). Ours: tip position / velocity std 0.04-0.05 (m, m/s), contact
  # forces std 0.6 N, 99th percentile 2 N (plugins/ssm/docs/results.md, section 4).
  proprio_scale: 10.0
  force_torque_scale: 0.3

trainer:
  max_epochs: 100

evaluators:
  ssm:
    prediction:
      horizon: 11
      conditions:
        clean: []
