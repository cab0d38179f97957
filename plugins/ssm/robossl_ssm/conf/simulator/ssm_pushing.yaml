# Planar pushing (section 3.10.1): velocity-commanded tip, square plate, top camera 64x64 gray,
# proprioception and wrist force-torque sampled `substeps` times per frame.
name: ssm.pushing
substeps: 32            # high-rate samples per frame (the windows' length)
control_timestep: 0.25  # seconds per frame: 4 Hz images as in the dissertation
image_size: 64
