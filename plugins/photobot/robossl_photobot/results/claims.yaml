# Chapter 6 (PhotoBot): what the dissertation claims, and the rule that decides each claim from
# our metrics. `robossl claims --plugin photobot` prints the verdicts; `robossl claims record
# <run dir>` records a measurement (commit the file under records/). The view adjustment is
# scored on the simulated studio's cross-scene pairs (docs/results.md): a learned matcher
# against the suggestion-only view; the semantic oracle is a stand-in and decides no claim.
claims:
  - id: fig6_6b_dino_adjustment_matches_the_reference
    figure: Fig 6.6b
    statement: >-
      With the DINO path's semantic matches, PnP and the adjustment loop, the final photo's
      layout matches the reference better (lower keypoint error) than the suggestion-only view
      on more than half of the pairs. The experiment's DINO path is a tiny ViT/8 with seeded
      random weights at 96 px: the dissertation's ViT-S/8 weights cannot be fetched here
      (`dino_weights=<file>` loads them).
    dissertation: "PhotoBot's photos matched the reference better than Reference Suggestion Only in all three emotion categories (20 users)"
    command: >-
      robossl experiment=photobot/paper evaluators=[photobot_view_match]
      evaluators.photobot.view_match.study.num_pairs=24
    rule:
      test: rate
      counts:
        successes: eval/photobot.view_match/better_pairs/dino/keypoint_error_px
        trials: eval/photobot.view_match/tested_pairs/dino/keypoint_error_px
      at_least: 0.5

  - id: fig6_6b_dense_adjustment_matches_the_reference
    figure: Fig 6.6b (descriptors learned here)
    statement: >-
      The same loop with dense descriptors the robot learned from its own RGB-D views and arm
      poses (Dense Object Nets' pixelwise contrastive loss: ours, in place of the DINO ViT-S/8
      weights that cannot be fetched here) improves the layout on more than half of the
      pairs. Train them first: `robossl experiment=photobot/dense
      hydra.run.dir=outputs/photobot_dense` (about 6 CPU minutes).
    dissertation: "PhotoBot's photos matched the reference better than Reference Suggestion Only in all three emotion categories (20 users)"
    command: >-
      robossl experiment=photobot/paper evaluators=[photobot_view_match]
      evaluators.photobot.view_match.study.num_pairs=24
      evaluators.photobot.view_match.matchers=[dense,oracle]
      evaluators.photobot.view_match.study.dense_weights=outputs/photobot_dense/checkpoints/last.ckpt
    rule:
      test: rate
      counts:
        successes: eval/photobot.view_match/better_pairs/dense/keypoint_error_px
        trials: eval/photobot.view_match/tested_pairs/dense/keypoint_error_px
      at_least: 0.5

  - id: fig6_6b_privileged_dense_adjustment_matches_the_reference
    figure: Fig 6.6b (descriptors learned here, PRIVILEGED supervision)
    statement: >-
      The same loop with dense descriptors trained also on pairs of two scenes matched by the
      simulator's object frames (privileged supervision the robot would not have) improves
      the layout on more than half of the pairs. Measured on seed 1's pairs: the variant's
      settings were chosen on seed 0's. Train them first: `robossl
      experiment=photobot/dense_privileged hydra.run.dir=outputs/photobot_dense_privileged`
      (about 9 CPU minutes).
    dissertation: "PhotoBot's photos matched the reference better than Reference Suggestion Only in all three emotion categories (20 users)"
    command: >-
      robossl experiment=photobot/paper evaluators=[photobot_view_match] seed=1
      evaluators.photobot.view_match.study.num_pairs=24
      evaluators.photobot.view_match.matchers=[dense_privileged,oracle]
      evaluators.photobot.view_match.study.dense_weights=outputs/photobot_dense_privileged/checkpoints/last.ckpt
    rule:
      test: rate
      counts:
        successes: eval/photobot.view_match/better_pairs/dense_privileged/keypoint_error_px
        trials: eval/photobot.view_match/tested_pairs/dense_privileged/keypoint_error_px
      at_least: 0.5

  - id: fig6_6b_sift_adjustment_matches_the_reference
    figure: Fig 6.6b (a non-learned matcher)
    statement: >-
      The same loop with SIFT and the ratio test, the non-learned matcher the chapter's
      semantic matches are meant to beat across instances, improves the layout on more than
      half of the pairs.
    dissertation: "not reported (the chapter argues hand-crafted features fail across instances)"
    command: >-
      robossl experiment=photobot/paper evaluators=[photobot_view_match]
      evaluators.photobot.view_match.study.num_pairs=24
    rule:
      test: rate
      counts:
        successes: eval/photobot.view_match/better_pairs/sift/keypoint_error_px
        trials: eval/photobot.view_match/tested_pairs/sift/keypoint_error_px
      at_least: 0.5

  - id: fig6_6a_user_preference
    figure: Fig 6.6a
    statement: Users prefer PhotoBot's photos to the No PhotoBot baseline for aesthetics and the query.
    dissertation: "better in two of three emotion categories, on par for happy (20 users)"
    rule:
      test: untested
      reason: "a user study with people; the simulated studio has no users to ask"
