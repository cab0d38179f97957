# Camera-pose error and layout IoU of the final photo against the suggestion-only initial
# view (our measured stand-in for the user study of Fig 6.6b).
view_match:
  name: photobot.view_match
  estimator: magsac
  threshold_px: 50.0
  scale_thresholds: true
  k: 30
  steps: 8
  patience: 2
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
