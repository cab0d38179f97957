# Pendulum rollouts under a fixed zero-mean Gaussian policy. Quick sizes; the dissertation's
# are num_episodes: 2048, episode_length: 32 (train_window: 16), 10% held out. 24 frames are
# the shortest episodes that hold Fig. 3.5's 4 conditioning + 20 predicted frames.
name: ssm.rollouts
num_episodes: 64
episode_length: 24
val_fraction: 0.1
batch_size: 32
train_window: null
action_mean: 0.0   # in half-ranges of the action spec
action_std: 0.5
num_workers: 2     # collection processes
loader_workers: 0
data_seed: 0       # one data set for every run seed; null: collect per run seed
