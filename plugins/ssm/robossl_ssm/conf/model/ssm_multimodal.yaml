# Multimodal SLV model (dissertation section 3.6, eq. 3.27): per-modality Gaussian experts times
# the GRU transition prior. Sizes of section 3.8 / REFERENCE.md (planar pushing).
name: ssm.multimodal
modalities: VHP          # V | VP | VH | VHP | VHP-C (concatenation baseline)
action_dim: 2            # planar velocity commands
dim_z: 16                # 16-D diagonal Gaussians
num_bases: 15            # linear base transitions mixed by the GRU
hidden_size: 256         # GRU units
lr: 3.0e-4               # Adam
rnn_grad_clip: 0.5       # gradient-norm clip of the transition network (section 3.8)
weight_norm: true        # on every layer except the GRU
transition_weight_norm: true  # the mixing layer and log-variance head too (false: checkpoints before 2026-12-15)
window_length: 32        # proprio / force-torque samples per image frame
proprio_channels: 6      # tip position and velocity (MIT data: 2, the tip position)
force_torque_channels: 6 # wrist force and torque (MIT data: 3, fx, fy and the torque about z)
proprio_scale: 1.0
force_torque_scale: 0.01 # force-torque scaled by 1/100 (the authors' simulated data)
initial_var: 20.0        # p(z_1) = N(0, 20 I): high uncertainty (section 3.3)
image_channels: 1
kl_weight: 1.0
kl_warmup_steps: 0       # ramp the KL weight from 0 over this many steps (0: off)
