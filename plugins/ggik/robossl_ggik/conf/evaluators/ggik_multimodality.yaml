# Figs 4.4-4.6 (section 4.8.3): DBSCAN (min_samples 1) of 32 samples per goal on the torus
# with the chordal metric, for three radii; pairwise joint-angle scatter of 1,000 samples.
ggik:
  multimodality:
    name: ggik.multimodality
    robot: null            # null: the dataset's first robot (the dissertation clusters the UR10)
    num_problems: 2000
    num_samples: 32
    eps: [0.01, 0.1, 1.0]
    scatter_samples: 1000
    problems: val
    max_graphs: 2048
    chunk_edges: null      # node pairs per decoder pass (speed); null: this CPU's calibrated chunk
