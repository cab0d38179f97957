# Fig 6.9: mean keypoint error per adjustment step for k correspondences per step.
keypoints:
  name: photobot.keypoints
  ks: [10, 20, 30, 40, 50]
  estimator: magsac
  threshold_px: 50.0
  scale_thresholds: true
  repeats: 3
  steps: 8
  study:                  # the pairs and their matcher (PairStudy)
    num_pairs: 4
    matcher: oracle
    outlier_rate: 0.3
    dino_weights: random
    dense_weights: shipped         # dense only: shipped | <photobot.dense checkpoint>
    cross_scene: true
    image_size: 96
    width: 128
    reference_width: 96
    ik_samples: 16
