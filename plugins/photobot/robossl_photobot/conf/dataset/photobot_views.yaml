# Pairs of arm-camera views of random studio scenes (never a Fig 6.7 preset) with pixel
# correspondences from depth and camera poses; renders cached. robossl_photobot/dense/views.py.
name: photobot.views
num_scenes: 60           # training scenes
views_per_scene: 5       # arm poses per scene, the first at home
image_size: 96           # render height, px (the evaluators' size)
width: 128
offset_m: 0.15           # other views up to this far from home
angle_deg: 15.0          # and turned up to this much
batch_size: 4            # view pairs per step
batches_per_epoch: 50    # steps between validations and checkpoints
matches: 1024            # matches per view pair
non_matches_per_match: 16
val_scenes: 8            # held-out scenes (render_seed + 1)
cross_instance_pairs: 0  # PRIVILEGED: scene pairs matched by the simulator's object frames (0: none)
cross_instance_share: 0.5  # share of a batch drawn from them
render_seed: null        # null: 1000 + the run seed
