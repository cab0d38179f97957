# Section 6.3.3: share of correct correspondences (within 10 px) by backend, on same-scene
# and cross-scene pairs.
correspondences:
  name: photobot.correspondences
  matchers: [oracle, sift, dino]
  k: 30
  tolerance_px: 10.0
  num_pairs: 4
  dino_weights: random
  dense_weights: shipped   # dense only: shipped | <photobot.dense checkpoint>
  image_size: 96
  width: 128
  reference_width: 96
  ik_samples: 16
