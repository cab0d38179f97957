# Fig 4.8 (section 4.8.7): share of GGIK samples inside the joint limits (1,000 Panda goals).
ggik:
  joint_limits:
    name: ggik.joint_limits
    robot: null            # null: the dataset's Panda, else its first robot
    num_problems: 1000
    num_samples: 32
    keep: 32
    problems: val
    tol: 1.0e-6            # radians past a limit still counted inside
    max_points: 4000       # configurations drawn in the figure
    max_graphs: 2048
    chunk_edges: null      # node pairs per decoder pass (speed); null: this CPU's calibrated chunk
