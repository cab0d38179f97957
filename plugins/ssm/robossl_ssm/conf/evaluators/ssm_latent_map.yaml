# Latent maps (Figs. 3.3, 3.6): inferred and predicted latents coloured by the true state,
# with R^2 of linear probes (angles through cos/sin).
ssm:
  latent_map:
    name: ssm.latent_map
    num_condition: 4
    horizon: 20
    occluded_frames: 2     # of the conditioning frames, boxed (Fig. 3.6: 2 of 4)
    occlusion_level: 0.3
    max_batches: 4
    max_points: 4000
    angle_columns: null     # state columns probed through cos/sin (null: columns named "angle")
