# Fig 4.7 (section 4.8.4): time of Algorithm 1 for one goal vs samples and DOF (random robots).
ggik:
  timing:
    name: ggik.timing
    samples: [1, 4, 16, 64, 256, 1024]
    dofs: [6, 12, 18, 24, 30, 36]
    repeats: 5
    warmup: 1
    max_graphs: 1024
    chunk_edges: null      # node pairs per decoder pass (speed); null: this CPU's calibrated chunk
