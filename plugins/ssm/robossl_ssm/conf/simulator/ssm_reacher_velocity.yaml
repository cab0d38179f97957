# The dissertation's UR10 reacher (section 3.9.2) in simulation: the dm_control two-link reacher
# under joint-velocity control (MuJoCo velocity servos), 0.5 s per step, |u| <= 1 rad/s.
name: ssm.reacher
control_mode: velocity
action_repeat: 25   # physics steps of 0.02 s per action and frame (0.5 s per step)
max_speed: 1.0      # rad/s: 0.5 rad per step at the bound
image_size: 64
