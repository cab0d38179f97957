# Chapter 3 (latent state-space models): what the dissertation claims, and the rule that decides
# each claim from our metrics. `robossl claims --plugin ssm` prints the verdicts;
# `robossl claims record <run dir>` records a measurement (commit the file under records/).
# The CPU protocol of the velocity reacher trains in about 30 CPU minutes and evaluates in 10
# (docs/results.md, section 8); the command below does both in one run.
claims:
  - id: fig3_10_clean_mpc_beats_doing_nothing
    figure: Fig 3.10 (N_o = 0)
    statement: >-
      With clean images, latent MPC (eq. 3.28) on the velocity reacher costs less than u = 0
      from the same start: the share of episodes cheaper than u = 0 is above one half.
    dissertation: "MPC tracks the goal image (the premise of Figs 3.10-3.11)"
    command: >-
      robossl experiment=ssm/reacher_velocity trainer=cpu dataset.num_episodes=512
      dataset.num_workers=0 model.window=8 model.lr=1e-3 model.kl_warmup_steps=200
      trainer.max_epochs=130 evaluators=[ssm_mpc,ssm_latent_map] evaluators.ssm.mpc.trials=6
      evaluators.ssm.mpc.repeats=2
    rule:
      test: rate
      counts:
        rate: eval/ssm.mpc/heteroscedastic/No0_D0/beats_zero
        trials: eval/ssm.mpc/heteroscedastic/No0_D0/episodes
      at_least: 0.5

  - id: fig3_10_weighting_lowers_tracking_cost
    figure: Fig 3.10
    statement: >-
      Under occlusions, the heteroscedastic weighting lowers the MPC's tracking cost against
      the homoscedastic model, paired by occlusion setting (same starts and occlusions; the
      clean setting N_o = 0 is one of the pairs).
    dissertation: "lower cost with the weighting in every occlusion setting (6 trials x 5 repeats)"
    command: >-
      robossl experiment=ssm/reacher_velocity trainer=cpu dataset.num_episodes=512
      dataset.num_workers=0 model.window=8 model.lr=1e-3 model.kl_warmup_steps=200
      trainer.max_epochs=130 evaluators=[ssm_mpc,ssm_latent_map] evaluators.ssm.mpc.trials=6
      evaluators.ssm.mpc.repeats=2
    rule:
      test: paired
      a: eval/ssm.mpc/heteroscedastic/No*/cost
      b: eval/ssm.mpc/homoscedastic/No*/cost
      expect: less
      method: sign

  - id: table3_2_mit_pushing
    figure: Tables 3.2-3.3
    statement: The multimodal models' orderings on the MIT pushing data.
    dissertation: "VHP best on MIT pushing (Tables 3.2, 3.3)"
    rule:
      test: untested
      reason: "the MIT pushing data is not on this machine (the loader is built and tested: docs/results.md 5.1)"
