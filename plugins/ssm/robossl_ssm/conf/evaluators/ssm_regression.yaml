# Plate-position regression from frozen latents (section 3.10.3, Table 3.3): least squares from
# filtered and from predicted latents; errors in cm.
ssm:
  regression:
    name: ssm.regression
    num_condition: 4
    horizon: 11
    target_columns: [0, 1]  # plate x, y of the pushing state [x, y, yaw]
    unit_scale: 100.0       # metres -> centimetres
    max_train_batches: 16
    max_batches: null
    probes: [linear]        # linear (synthetic data, Fig. 3.17a) and/or mlp (MIT data, Table 3.3)
    mlp_hidden: [64, 64]    # the MLP probe's hidden layers (MIT data: [50])
    pusher_columns: null    # [0, 1]: also probe the pusher tip (what else the latent holds)
