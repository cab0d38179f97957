# @package _global_
# PhotoBot (chapter 6) in 49 s of CPU (797 s wall at load 11-15 on 2 cores, including the
# gallery's generation: bash benchmarks/quick_times.sh photobot), no model: a 12-photo generated gallery for
# reference suggestion, and oracle correspondences (30 % outliers) on 2 cross-scene pairs
# for Figs 6.8/6.9 and the view-match table. Sizes of the paper: experiment=photobot/paper.
#   robossl experiment=photobot/quick
defaults:
  - override /evaluators: [photobot_suggestion, photobot_ransac, photobot_keypoints, photobot_view_match]

fit: false
note: >-
  photobot/quick is sized to run (under a minute of CPU), not to reproduce the dissertation: the
  paper's sizes are experiment=photobot/paper; the measured numbers and their commands are in
  plugins/photobot/docs/results.md.
optimized_metric: eval/view_match/final/keypoint_error_px

evaluators:
  suggestion: {num_images: 12, image_size: 64, num_queries: 12}
  ransac: {study: {num_pairs: 2}, repeats: 1, steps: 4}
  keypoints: {ks: [10, 30, 50], study: {num_pairs: 2}, repeats: 1, steps: 4}
  view_match: {study: {num_pairs: 2}, steps: 4}
