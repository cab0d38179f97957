# Chapter 5 (PvP): what the dissertation claims, and the rule that decides each claim from our
# metrics. `robossl claims --plugin pvp` prints the verdicts; `robossl claims record <run dir>`
# records a measurement (commit the file under records/). Collection runs uninterrupted
# cycles on sensed grasps (docs/results.md); the simulator's state only scores.
claims:
  - id: fig5_7_ccg_tr_fewer_interventions
    figure: Fig 5.7
    statement: >-
      Collecting with both CCG and tactile regrasping (TR) needs fewer human interventions per
      cycle than collecting with neither (same scene seeds, default pad contact).
    dissertation: "128 cycles per setting: naive 15 failures, CCG 3, CCG + TR 0"
    command: >-
      robossl simulator=pvp_dish_rack simulator.image_size=64 evaluators=[pvp_collection]
      fit=false seed=0
    rule:
      test: rate_difference
      a:
        successes: eval/pvp.collection/pad_pairs/naive/interventions
        trials: eval/pvp.collection/pad_pairs/naive/cycles
      b:
        successes: eval/pvp.collection/pad_pairs/ccg_tr/interventions
        trials: eval/pvp.collection/pad_pairs/ccg_tr/cycles
      at_least: 0.0

  - id: fig5_7_ccg_fewer_interventions
    figure: Fig 5.7
    statement: >-
      Collecting with CCG alone needs fewer interventions per cycle than collecting with
      neither.
    dissertation: "naive 15 failures against CCG 3 in 128 cycles"
    command: >-
      robossl simulator=pvp_dish_rack simulator.image_size=64 evaluators=[pvp_collection]
      fit=false seed=0
    rule:
      test: rate_difference
      a:
        successes: eval/pvp.collection/pad_pairs/naive/interventions
        trials: eval/pvp.collection/pad_pairs/naive/cycles
      b:
        successes: eval/pvp.collection/pad_pairs/ccg/interventions
        trials: eval/pvp.collection/pad_pairs/ccg/cycles
      at_least: 0.0

  - id: fig5_7_tr_fewer_interventions_with_ccg
    figure: Fig 5.7
    statement: >-
      Adding tactile regrasping to CCG needs fewer interventions per cycle than CCG alone.
    dissertation: "CCG 3 failures against CCG + TR 0 in 128 cycles"
    command: >-
      robossl simulator=pvp_dish_rack simulator.image_size=64 evaluators=[pvp_collection]
      fit=false seed=0
    rule:
      test: rate_difference
      a:
        successes: eval/pvp.collection/pad_pairs/ccg/interventions
        trials: eval/pvp.collection/pad_pairs/ccg/cycles
      b:
        successes: eval/pvp.collection/pad_pairs/ccg_tr/interventions
        trials: eval/pvp.collection/pad_pairs/ccg_tr/cycles
      at_least: 0.0

  - id: table5_1_policy_places
    figure: Table 5.1
    statement: >-
      The Gaussian-mixture vision policy trained by behaviour cloning on noise-augmented PvP
      demonstrations places a grasped plate in the rack from held-out starts at least as
      often as the dissertation's weakest policy of Table 5.1 (72 %).
    dissertation: "87.78 % (62/70) for this policy; 71.67-87.78 % over Table 5.1's four"
    command: robossl -m experiment=pvp/placing_cpu seed=0,1,2
    when: {model.name: pvp.bc, model.head: gmm, dataset.noise: true}
    rule:
      test: rate
      counts:
        successes: eval/pvp.placing/successes
        trials: eval/pvp.placing/rollouts
      at_least: 0.72
