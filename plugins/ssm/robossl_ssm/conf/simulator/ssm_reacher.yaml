# Visual reacher (section 3.9.2 stand-in): dm_control two-link reacher, top camera, 2-D torques
# (control_mode: torque, the default; ssm_reacher_velocity is the dissertation's velocity control).
name: ssm.reacher
action_repeat: 5   # physics steps of 0.02 s per action and frame (0.1 s per step)
image_size: 64
