# Plate-position regression from frozen latents (section 3.10.3, Table 3.3): least squares from
# filtered and from predicted latents; errors in cm.
regression:
  name: ssm.regression
  num_condition: 4
  horizon: 11
  target_columns: [0, 1]  # plate x, y of the pushing state [x, y, yaw]
  unit_scale: 100.0       # metres -> centimetres
  max_train_batches: 16
  max_batches: null
  probes: [linear]        # linear (Table 3.3) and/or mlp (is the plate there, but not linearly?)
  pusher_columns: null    # [0, 1]: also probe the pusher tip (what else the latent holds)
