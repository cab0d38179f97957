# Table 4.4 (section 4.8.5): 32 solutions per goal from GGIK, from the local solver seeded by
# GGIK, and from the local solver seeded at random; errors and ms per solution.
ggik:
  refinement:
    name: ggik.refinement
    robots: null           # null: the dataset's robots (10,000 goals over five robots in the paper)
    num_problems: 2000
    num_samples: 32
    keep: 32
    local_iters: 100
    problems: val
    pos_tol_mm: 1.0
    rot_tol_deg: 1.0
    max_graphs: 2048
    chunk_edges: null      # node pairs per decoder pass (speed); null: this CPU's calibrated chunk
