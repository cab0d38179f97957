# @package _global_
# Which decoder output trains faster (issue "Chapters 3-4 fidelity", item 3): one Panda model
# per output step at equal compute, from scratch, with the settled objective (KL warm-up to
# beta = 1, a many-draw KL, checkpoints chosen by the error of decoded prior samples) and
# section 4.3.3's node types. Run it once per output step (plugins/ggik/docs/training.md,
# "Decoder output at equal compute"):
#   robossl experiment=ggik/decoder_output model.output=egnn
#   robossl experiment=ggik/decoder_output model.output=egnn model.coord_gain=1
#   robossl experiment=ggik/decoder_output model.output=anchors
defaults:
  - override /dataset: ggik_ik_problems
  - override /model: ggik
  - override /trainer: cpu
  - override /evaluators: [ggik_accuracy, ggik_multimodality]

dataset:
  robots: panda
  num_train: 20000
  num_val: 1000
  batch_size: 64

model:                   # the shipped models' size, as experiment=ggik/objective
  hidden: 64
  num_layers: 4
  node_types: dissertation
  lr: 1.0e-3
  lr_step_epochs: 100
  beta: 1.0
  beta_start: 1.0e-3
  beta_warmup_steps: 400 # the objective runs' share of warm-up (800 of 1,250 steps)
  kl_samples: 16

trainer:
  max_epochs: 2          # 626 steps of 64: three runs fit the CPU budget (half ggik/objective's)

monitor: val/prior_point_err
optimized_metric: eval/ggik.accuracy/pos_err_mm_mean

evaluators:              # CPU-sized: 200 / 100 goals instead of the dissertation's 2,000
  ggik:
    accuracy: {num_problems: 200, max_graphs: 1024}
    multimodality: {num_problems: 100, scatter_samples: 320, max_graphs: 1024}
