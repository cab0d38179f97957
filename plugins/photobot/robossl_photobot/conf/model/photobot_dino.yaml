# DINO self-distillation of a small ViT (Caron et al., 2021) on studio renders: the project's
# own descriptor backbone for the correspondence evaluators (dino_weights=<run>/checkpoints/last.ckpt).
# The schedules span trainer.max_steps. robossl_photobot/dino_model.py.
name: photobot.dino
variant: tiny              # ViT/8, 96-dim, 4 blocks (0.45 M parameters); vit_s8: DINO's ViT-S/8
out_dim: 256               # projection-head outputs K
lr: 1.0e-4                 # peak AdamW learning rate (warm-up, then cosine to 1 %)
weight_decay: 0.04
momentum: 0.996            # teacher EMA momentum at the first step (rises to 1)
warmup: 0.1                # share of the steps the learning rate warms up over
global_size: 64            # global crop side, px
local_size: 32             # local crop side, px
local_crops: 4
global_scale: [0.4, 1.0]   # area share of the image a global crop covers
local_scale: [0.05, 0.4]
hue: 0.0                   # hue jitter, share of +-180 degrees (0: none)
teacher_temp: 0.04         # teacher softmax temperature
