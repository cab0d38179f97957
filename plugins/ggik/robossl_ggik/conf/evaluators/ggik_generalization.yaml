# Table 4.3 (section 4.8.2): robots not seen in training (for a model trained on random
# robots: the commercial arms), 50 samples per goal, fresh goals. random_robots > 0 adds
# Algorithm-2 robots drawn with a generator apart from the training data's.
ggik:
  generalization:
    name: ggik.generalization
    robots: [kuka, lwa4d, lwa4p, ur10]
    random_robots: 0
    random_dof: [6, 7]
    num_problems: 2000
    num_samples: 50
    keep: 50
    pos_tol_mm: 1.0
    rot_tol_deg: 1.0
    baseline_random: true
    max_graphs: 2048
    chunk_edges: null      # node pairs per decoder pass (speed); null: this CPU's calibrated chunk
