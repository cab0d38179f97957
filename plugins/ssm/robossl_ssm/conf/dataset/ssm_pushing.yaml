# Pushing rollouts: the tip starts behind the plate and the fixed Gaussian policy has a forward
# mean, so most episodes push. Quick sizes; the dissertation's are num_episodes: 4800,
# episode_length: 16 (4,320 train / 480 held out).
name: ssm.rollouts
num_episodes: 64
episode_length: 16
val_fraction: 0.1
batch_size: 32
train_window: null
action_mean: [0.5, 0.0]   # in half-ranges of the velocity limit (0.1 m/s): forward 5 cm/s
action_std: 0.5
window: 32                # proprio / force-torque samples per frame (= simulator.substeps)
num_workers: 2
loader_workers: 0
data_seed: 0
