# @package _global_
# The multimodal model on the MIT pushing dataset (section 3.10; Tables 3.2 and 3.3): 2,332
# pushes of ellipses on four surfaces (2,099 train / 233 held out), 48 frames at 18 Hz with 10
# samples per frame of the tip position (proprioception, 2) and fx, fy, tau_z (haptics, 3);
# condition on 5 frames and predict 37; regress the object position with an MLP of one hidden
# layer of 50 units. Needs the data (not shipped):
#   robossl -m experiment=ssm/mit_pushing dataset.root=<folder> \
#     model.modalities=V,VP,VH,VHP,VHP-C seed=0,1,2
#   robossl report outputs/multirun/<stamp>
defaults:
  - override /dataset: ssm_mit_pushing
  - override /model: ssm_multimodal
  - override /evaluators: [ssm_prediction, ssm_regression]

dataset:
  max_episodes: 2332
  batch_size: 32

model:
  modalities: VHP
  action_dim: 2
  dim_z: 16
  window_length: 10
  proprio_channels: 2
  force_torque_channels: 3
  proprio_scale: 1.0        # tip x, y in metres, as the authors' MIT runs
  force_torque_scale: 1.0   # newtons unscaled, as the authors' MIT runs (1/100 was for their
                            # simulated sensor)

trainer:
  max_epochs: 100

evaluators:
  ssm:
    prediction:
      num_condition: 5
      horizon: 37
      conditions:
        clean: []
    regression:
      num_condition: 5
      horizon: 37
      target_columns: [0, 1]    # object x, y (m)
      unit_scale: 100.0         # cm, as Table 3.3
      probes: [mlp]
      mlp_hidden: [50]
      max_train_batches: null
