# Dense descriptors learned from the robot's own RGB-D views and arm poses with the pixelwise
# contrastive loss of Dense Object Nets (Florence et al., 2018). robossl_photobot/dense/model.py.
# The matcher reads checkpoints/last.ckpt (dense_weights=<path>).
name: photobot.dense
dim: 16                  # descriptor dimension
width: 32                # channels of the network's first level (0.46 M parameters at 32)
margin: 0.5              # non-matches are pushed this far apart
non_match_weight: 1.0
hue: 1.0                 # hue jitter per view, share of +-180 degrees
lr: 1.0e-3               # peak AdamW learning rate, cosine to 1 % over trainer.max_steps
weight_decay: 1.0e-4
saliency_weight: 0.0      # > 0: a saliency head learnt from subject masks (privileged pairs only)
