# Fig 6.9: mean keypoint error per adjustment step for k correspondences per step.
photobot:
  keypoints:
    name: photobot.keypoints
    ks: [10, 20, 30, 40, 50]
    estimator: magsac
    threshold_px: 50.0
    scale_thresholds: true
    repeats: 3
    steps: 8
    study:                  # the pairs (PairStudy); studios from the run's simulator
      num_pairs: 6          # cycling through presets
      presets: [mug_and_book, plate_and_utensils, mug_and_book_distractors, plate_and_utensils_distractors, human_and_cellphone, confident_human]
      matcher: oracle       # oracle (the semantic oracle) | sift | dino | dense | dense_privileged
      outlier_rate: 0.3     # oracle only: share of structured outliers
      oracle_noise_px: 1.0  # oracle only: localisation noise, std in px
      dino_weights: random  # dino only: random | <our checkpoint> | <official ViT-S/8>
      dense_weights: shipped   # dense only: shipped | <photobot.dense checkpoint>
      cross_scene: true
      image_size: 96        # the robot camera
      width: 128
      reference_size: 120   # the reference camera: other resolution, aspect and intrinsics
      reference_width: 90
      reference_fovy: 48.0
      reference_offset_m: 0.2
      reference_angle_deg: 15.0
      reference_style: none # none | stylization | posterise | hue
