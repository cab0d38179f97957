# Tables 4.1 / 4.2 (section 4.8.1): per robot, num_problems goals, the best `keep` of
# `num_samples` GGIK samples; per problem mean/min/max error, then mean, Q1, Q3 over problems
# (mm, degrees), plus the same selection over uniformly random configurations as a baseline.
ggik:
  accuracy:
    name: ggik.accuracy
    robots: null           # null: the dataset's robots (all five for a random-robot dataset)
    num_problems: 2000     # per robot, as the dissertation
    num_samples: 32
    keep: 32
    problems: val          # val: the dataset's held-out problems | fresh: new random goals
    pos_tol_mm: 1.0        # success_rate: best sample within these
    rot_tol_deg: 1.0
    baseline_random: true
    max_graphs: 2048       # graphs per decoder pass (memory)
    chunk_edges: null      # node pairs per decoder pass (speed); null: this CPU's calibrated chunk
