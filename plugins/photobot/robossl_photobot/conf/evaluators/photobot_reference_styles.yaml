# Section 6.4.4 as an evaluation: the view match of photobot_view_match with references
# restyled (OpenCV stylization, posterisation, hue rotation), per style and matcher.
photobot:
  reference_styles:
    name: photobot.reference_styles
    styles: [none, stylization, posterise, hue]
    matchers: [sift, dino, oracle]   # oracle: the semantic oracle, shown beside, never a headline
    estimator: magsac
    threshold_px: 50.0
    scale_thresholds: true
    k: 30
    steps: 8
    patience: 2
    study:                  # the pairs (PairStudy); studios from the run's simulator
      num_pairs: 6          # cycling through presets
      presets: [mug_and_book, plate_and_utensils, mug_and_book_distractors, plate_and_utensils_distractors, human_and_cellphone, confident_human]
      matcher: oracle       # not used here: `matchers` above
      outlier_rate: 0.3     # oracle only: share of structured outliers
      oracle_noise_px: 1.0  # oracle only: localisation noise, std in px
      dino_weights: random  # dino only: random | <our checkpoint> | <official ViT-S/8>
      cross_scene: true
      image_size: 96        # the robot camera
      width: 128
      reference_size: 120   # the reference camera: other resolution, aspect and intrinsics
      reference_width: 90
      reference_fovy: 48.0
      reference_offset_m: 0.2
      reference_angle_deg: 15.0
      reference_style: none # none | stylization | posterise | hue
