# Primary config of every robossl run. Groups a chapter adds (model/, dataset/, simulator/,
# evaluators/, experiment/<chapter>/) come from the plugins' config packages.
defaults:
  - _self_
  - paths: default
  - hydra: default
  - trainer: default
  - logger: tensorboard
  - simulator: null
  - dataset: null
  - model: null
  - evaluators: []
  - experiment: null
  - hparams_search: null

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
# CPU threads of this job: a number, or auto = (cores - 1) / parallel jobs of a joblib sweep,
# at least 1. Small networks on a shared CPU run fastest on few threads (docs/configs.md).
threads: auto
# A NaN or infinite training loss: warn (the run goes on) or stop (exit non-zero).
on_nonfinite: warn
# Also save checkpoints/last.ckpt every this many minutes inside an epoch (null: epoch ends,
# SIGTERM and Ctrl-C only). Useful with long epochs or trainer.max_time.
checkpoint_every_minutes: null
# float32 matmuls: highest (exact), high (TF32 on GPUs that have it) or medium (bfloat16).
# Models may keep parts that need exact float32 out of it (GGIK's KL).
matmul_precision: highest
# One line the run's summary ends with: quick experiments say they are sized to run, not to
# reproduce, and where the paper-size command and numbers are.
note: null

simulator: null
dataset: null
model: null
evaluators: {}
