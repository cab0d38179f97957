# @package _global_
# PhotoBot (chapter 6) in about 1 CPU minute (bash benchmarks/quick_times.sh photobot), no
# model: a 12-photo generated gallery for reference suggestion, and semantic-oracle
# correspondences (30 % structured outliers) on 2 cross-scene pairs for Figs 6.8/6.9; the
# view-match table with SIFT beside the oracle. Sizes of the paper: experiment=photobot/paper.
#   robossl experiment=photobot/quick
defaults:
  - override /simulator: photobot_studio
  - override /evaluators: [photobot_suggestion, photobot_ransac, photobot_keypoints, photobot_view_match]

fit: false
note: >-
  photobot/quick is sized to run (a few CPU minutes), not to reproduce the dissertation: the
  paper's sizes are experiment=photobot/paper; the measured numbers and their commands are in
  plugins/photobot/docs/results.md.
optimized_metric: eval/photobot.view_match/final/sift/keypoint_error_px

# the studios of every pair: each seed its own room, table, lighting and clutter
simulator: {vary: true, ik_samples: 16}

evaluators:
  photobot:
    suggestion: {num_images: 12, image_size: 64, num_queries: 12}
    ransac: {study: {num_pairs: 2}, repeats: 1, steps: 4}
    keypoints: {ks: [10, 30, 50], study: {num_pairs: 2}, repeats: 1, steps: 4}
    view_match: {matchers: [sift, oracle], study: {num_pairs: 2, presets: [mug_and_book, human_and_cellphone]}, steps: 4}
