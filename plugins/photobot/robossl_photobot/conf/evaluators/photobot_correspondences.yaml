# Section 6.3.3: share of correct correspondences (within 10 px) by backend, on same-scene
# and cross-scene pairs; needs simulator=photobot_studio (simulator.vary=true: rooms differ).
photobot:
  correspondences:
    name: photobot.correspondences
    matchers: [oracle, sift, dino]
    k: 30
    tolerance_px: 10.0
    num_pairs: 4
    dino_weights: random
    dense_weights: shipped   # dense only: shipped | <photobot.dense checkpoint>
    study:                  # the pairs' cameras and scenes (PairStudy); studios from the simulator
      presets: [mug_and_book, plate_and_utensils, mug_and_book_distractors, plate_and_utensils_distractors, human_and_cellphone, confident_human]
      image_size: 96
      width: 128
      reference_size: 120
      reference_width: 90
      reference_fovy: 48.0
      reference_offset_m: 0.2
      reference_angle_deg: 15.0
