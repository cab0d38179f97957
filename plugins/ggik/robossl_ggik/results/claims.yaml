# Chapter 4 (GGIK): what the dissertation claims, and the rule that decides each claim from our
# metrics. `robossl claims --plugin ggik` prints the verdicts; `robossl claims record <run dir>`
# records a measurement (commit the file it writes under records/).
claims:
  - id: table4_1_panda_accuracy
    figure: Table 4.1
    statement: >-
      A Panda model's best 32 of 32 samples per goal land within twice the dissertation's mean
      position error (1,000 held-out goals; the shipped CPU-trained model).
    dissertation: "5.8 mm mean position error, 0.4 deg (2,000 goals, 512k training problems)"
    command: >-
      robossl experiment=ggik/shipped
      evaluators=[ggik_accuracy,ggik_refinement,ggik_joint_limits,ggik_multimodality]
      evaluators.ggik.accuracy.num_problems=1000 evaluators.ggik.refinement.num_problems=1000
      evaluators.ggik.joint_limits.num_problems=300 evaluators.ggik.multimodality.num_problems=200
    when: {model.pretrained: panda}  # the shipped Panda model, not a quick run's
    rule: {test: value, metric: eval/ggik.accuracy/pos_err_mm_mean, at_most: 11.6, unit: mm}

  - id: table4_1_beats_random_configurations
    figure: Table 4.1
    statement: >-
      GGIK's samples land closer to the goal than the same best-of-N selection over uniformly
      random configurations (a baseline that needs no learning), measured in the same run.
    dissertation: "implied by 5.8 mm (random configurations: hundreds of mm)"
    command: >-
      robossl experiment=ggik/shipped
      evaluators=[ggik_accuracy,ggik_refinement,ggik_joint_limits,ggik_multimodality]
      evaluators.ggik.accuracy.num_problems=1000 evaluators.ggik.refinement.num_problems=1000
      evaluators.ggik.joint_limits.num_problems=300 evaluators.ggik.multimodality.num_problems=200
    when: {model.pretrained: panda}  # the shipped Panda model, not a quick run's
    rule:  # a sign test over goals: GGIK's mean error below the baseline's on most of them
      test: rate
      counts:
        successes: eval/ggik.accuracy/vs_random/problems_ahead
        trials: eval/ggik.accuracy/vs_random/problems_decided
      at_least: 0.5

  - id: table4_4_ggik_seeds_refine
    figure: Table 4.4
    statement: >-
      A local solver seeded with GGIK's samples converges more of its 32 solutions (within
      1 mm / 1 deg) than the same solver from random seeds, on most goals (1,000 Panda goals).
    dissertation: "TRAC-IK + GGIK more accurate than TRAC-IK + rand (10,000 goals, 5 robots)"
    command: >-
      robossl experiment=ggik/shipped
      evaluators=[ggik_accuracy,ggik_refinement,ggik_joint_limits,ggik_multimodality]
      evaluators.ggik.accuracy.num_problems=1000 evaluators.ggik.refinement.num_problems=1000
      evaluators.ggik.joint_limits.num_problems=300 evaluators.ggik.multimodality.num_problems=200
    when: {model.pretrained: panda}  # the shipped Panda model, not a quick run's
    rule:  # a sign test over goals
      test: rate
      counts:
        successes: eval/ggik.refinement/local_ggik_vs_random/problems_ahead
        trials: eval/ggik.refinement/local_ggik_vs_random/problems_decided
      at_least: 0.5

  - id: fig4_8_joint_limits
    figure: Fig 4.8
    statement: >-
      A Panda model's samples are almost always inside the joint limits: at least 90 % of
      samples inside all seven limits (our reading of "almost always").
    dissertation: "almost always within the limits (1,000 goals; a model trained on limited data)"
    command: >-
      robossl experiment=ggik/shipped
      evaluators=[ggik_accuracy,ggik_refinement,ggik_joint_limits,ggik_multimodality]
      evaluators.ggik.accuracy.num_problems=1000 evaluators.ggik.refinement.num_problems=1000
      evaluators.ggik.joint_limits.num_problems=300 evaluators.ggik.multimodality.num_problems=200
    when: {model.pretrained: panda}  # the shipped Panda model, not a quick run's
    rule: {test: value, metric: eval/ggik.joint_limits/within_limits_rate, at_least: 0.9}

  - id: table4_2_one_model_five_robots
    figure: Table 4.2
    statement: >-
      One model for five robots reaches each robot's goals within twice the dissertation's
      error for its hardest robot, the UR10.
    dissertation: "UR10 9.3 mm (the hardest of five; 2,000 goals per robot)"
    command: >-
      robossl experiment=ggik/shipped_multi_robot
      evaluators=[ggik_accuracy,ggik_refinement,ggik_multimodality]
      evaluators.ggik.accuracy.num_problems=200 evaluators.ggik.refinement.num_problems=200
      evaluators.ggik.multimodality.num_problems=200
    when: {model.pretrained: multi_robot}  # the shipped five-robot model
    rule: {test: value, metric: eval/ggik.accuracy/ur10/pos_err_mm_mean, at_most: 18.6, unit: mm}

  - id: table4_3_unseen_robots
    figure: Table 4.3
    statement: A model trained on random robots generalises to arms it never saw.
    dissertation: "errors of a few cm on unseen arms (4.096 M training problems)"
    rule:
      test: untested
      reason: >-
        needs a random-robot model trained on 4.096 M problems (a GPU run of days); the
        five-robot model on 8 random arms is measured in docs/results.md instead

  - id: fig4_7_time_flat_in_samples
    figure: Fig 4.7
    statement: Sampling time is flat in the number of samples and the DOF on a GPU (10-25 ms).
    dissertation: "10-25 ms for 1-256 samples, any DOF (NVIDIA Quadro RTX 8000)"
    rule: {test: untested, reason: "a GPU timing; this project has no GPU in CI or on its machine"}

  - id: table4_5_egnn_beats_backbones
    figure: Table 4.5
    statement: The E(3)-equivariant backbone samples more accurately than MPNN, GAT, GCN, SAGE.
    dissertation: "EGNN lowest error of five backbones (paper-size training each)"
    rule:
      test: untested
      reason: "five paper-size trainings (robossl -m experiment=ggik/ablation model.backbone=...): GPU work"
