# The placing baseline without vision: at step t, the training demonstrations' mean action
# at step t (robossl_pvp/baselines.py). Fits in one epoch (no gradient steps).
name: pvp.mean_trajectory
max_length: 120
