# @package _global_
# Optuna study over `optimized_metric`. A plugin's own search files extend this one and set
# hydra.sweeper.params, e.g. `model.lr: interval(1e-4, 1e-2)`.
defaults:
  - override /hydra/sweeper: optuna

hydra:
  mode: MULTIRUN
  sweeper:
    direction: minimize
    study_name: null
    storage: null
    n_trials: 8
    n_jobs: 1
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: ${seed}
