# GGIK with the non-equivariant mpnn backbone (ablation, section 4.8.6); width matched to the EGNN's
# parameter count. Equivalent to `model=ggik model.backbone=mpnn`.
defaults:
  - ggik
backbone: mpnn
