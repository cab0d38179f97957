# Fig 6.8: mean keypoint error per adjustment step, no robust estimator vs RANSAC(tau) vs
# MAGSAC++ (max threshold), over reference/scene pairs and repeats (mean and std).
photobot:
  ransac:
    name: photobot.ransac
    repeats: 3
    steps: 8
    k: 30
    taus: [5.0, 10.0, 50.0, 200.0]   # px at the dissertation's 640 px width
    magsac_max_px: 50.0
    scale_thresholds: true           # x width / 640 (plugins/photobot/docs/results.md: why)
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
