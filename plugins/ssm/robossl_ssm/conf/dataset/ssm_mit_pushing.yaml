# The MIT pushing dataset (Yu et al. 2016) as 48-frame episodes (section 3.10.1). Needs the data:
# set root to the folder holding its push files (.h5, or the zip archives as downloaded).
name: ssm.mit_pushing
root: null
surfaces: [abs, delrin, plywood, pu]
shapes: [ellip1, ellip2, ellip3]
episode_length: 48
frame_rate: 18.0        # images per second
samples_per_frame: 10   # force / proprioceptive samples per frame: 180 Hz
image_size: 64
view: 0.4               # metres of floor seen, centred on the object's start
min_translation: 0.0    # drop crops in which the object moves less (m)
max_episodes: null      # the dissertation's subset: 2332 (2099 train / 233 held out)
random_start: true
val_fraction: 0.1
batch_size: 32
train_window: null
loader_workers: 0
data_seed: 0
