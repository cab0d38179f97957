# Visual pendulum (section 3.9.1): dm_control pendulum, side camera, 64x64 gray, torque in [-1, 1].
name: ssm.pendulum
action_repeat: 3   # physics steps of 0.02 s per action (the dissertation's action repeat)
image_size: 64
