# Fig 6.8: mean keypoint error per adjustment step, no robust estimator vs RANSAC(tau) vs
# MAGSAC++ (max threshold), over reference/scene pairs and repeats (mean and std).
ransac:
  name: photobot.ransac
  repeats: 3
  steps: 8
  k: 30
  taus: [5.0, 10.0, 50.0, 200.0]   # px at the dissertation's 640 px width
  magsac_max_px: 50.0
  scale_thresholds: true           # x width / 640 (plugins/photobot/docs/results.md: why)
  study:                           # the pairs and their matcher (PairStudy)
    num_pairs: 4
    matcher: oracle                # oracle | sift | dino | dense
    outlier_rate: 0.3              # oracle only
    dino_weights: random           # dino only: random | <our checkpoint> | <official ViT-S/8>
    dense_weights: shipped         # dense only: shipped | <photobot.dense checkpoint>
    cross_scene: true
    image_size: 96
    width: 128
    reference_width: 96
    ik_samples: 16
