# @package _global_
# PhotoBot (chapter 6) at the dissertation's sizes: a 75-photo gallery, 8 adjustment steps,
# 6 cross-scene reference/scene pairs (four object presets, two with a person) x 3 repeats,
# k in 10..50, in varied studios. No model is trained. view_match runs SIFT, the DINO path and
# the semantic oracle on the same pairs; Figs 6.8/6.9 use the oracle (it isolates PnP and
# outlier rejection) unless `evaluators.photobot.ransac.study.matcher=sift|dino`. Over an hour of CPU
# for all evaluators on a shared 2-core machine (plugins/photobot/docs/results.md: each one).
#   robossl experiment=photobot/paper
defaults:
  - override /simulator: photobot_studio
  - override /evaluators: [photobot_suggestion, photobot_ransac, photobot_keypoints, photobot_view_match]

fit: false
optimized_metric: eval/photobot.view_match/final/dino/keypoint_error_px

# the studios of every pair: each seed its own room, table, lighting and clutter
simulator: {vary: true, ik_samples: 16}

evaluators:
  photobot:
    suggestion: {num_images: 75, num_queries: 30}
    ransac: {study: {num_pairs: 6}, repeats: 3, steps: 8}
    keypoints: {ks: [10, 20, 30, 40, 50], study: {num_pairs: 6}, repeats: 3, steps: 8}
    view_match: {study: {num_pairs: 6}, steps: 8}
