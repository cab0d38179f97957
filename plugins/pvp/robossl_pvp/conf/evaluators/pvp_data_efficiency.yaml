# Fig 5.8 (section 5.4.3): placing success against the number of demonstrations, one small BC
# policy per size trained on PvP demonstrations and one on scripted kinesthetic ones (longer,
# more variable paths and timing), every model rolled out from the same picks. CPU-sized by
# default; the dissertation's curve goes up to 128 demonstrations (GPU).
data_efficiency:
  name: pvp.data_efficiency
  sizes: [1, 2]
  num_rollouts: 4
  max_steps: 40
  num_open: 5
  max_pick_attempts: 4
  target: plates
  noise: false
  max_attempts: null     # episodes per source: 4 x max(sizes)
  num_workers: 0         # PvP collection processes
  epochs: 5
  batch_size: 16
  lr: 1.0e-3
  head: gmm
  width: 16
  hidden: [128, 128]
  length_ratio: 1.4165   # 41.66 / 29.41 steps (5.4.3)
  length_cv: 0.1366      # 5.69 / 41.66
