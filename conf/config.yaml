# Primary config of every robossl run. Groups a chapter adds (model/, dataset/, simulator/,
# evaluators/, experiment/<chapter>/) come from the plugins' config packages.
defaults:
  - _self_
  - paths: default
  - hydra: default
  - trainer: default
  - logger: tensorboard
  - optional simulator: null
  - optional dataset: null
  - optional model: null
  - evaluators: []
  - optional experiment: null
  - optional hparams_search: null

# Seed of everything (data generation, initialisation, evaluators).
seed: 0
# false: skip training and run the evaluators only (e.g. PhotoBot, or a shipped model).
fit: true
# null | last (resume this run dir's checkpoints/last.ckpt) | <path> (evaluate that checkpoint).
ckpt: null
# null | <path>: train a new run starting from that checkpoint's weights (fine-tuning; the
# optimiser and learning-rate schedule start fresh).
init_weights: null
# Metric returned to sweepers (Optuna minimises or maximises it).
optimized_metric: val/loss
# Metric the checkpoint callback watches to keep checkpoints/best.ckpt.
monitor: val/loss
monitor_mode: min

simulator: null
dataset: null
model: null
evaluators: {}
