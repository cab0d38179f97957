# @package _global_
# PhotoBot (chapter 6) at the dissertation's sizes: a 75-photo gallery, 8 adjustment steps,
# 4 cross-scene reference/scene pairs x 3 repeats, k in 10..50. No model is trained.
# Oracle correspondences isolate PnP and outlier rejection; `evaluators.ransac.study.matcher=sift`
# (or dino with study.dino_weights) swaps in image features. ~20 CPU minutes with the oracle.
#   robossl experiment=photobot/paper
defaults:
  - override /simulator: photobot_studio
  - override /evaluators: [photobot_suggestion, photobot_ransac, photobot_keypoints, photobot_view_match]

fit: false
optimized_metric: eval/view_match/final/dino/keypoint_error_px

# the studios of every pair: each seed its own room, table, lighting and clutter
simulator: {vary: true, ik_samples: 16}

evaluators:
  suggestion: {num_images: 75, num_queries: 30}
  ransac: {study: {num_pairs: 6}, repeats: 3, steps: 8}
  keypoints: {ks: [10, 20, 30, 40, 50], study: {num_pairs: 6}, repeats: 3, steps: 8}
  view_match: {study: {num_pairs: 6}, steps: 8}
