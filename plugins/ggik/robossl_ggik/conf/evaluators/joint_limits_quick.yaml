# CPU-sized joint_limits.yaml for ggik/quick (same key `joint_limits`; select one of the two).
joint_limits:
  name: ggik.joint_limits
  robot: null
  num_problems: 100
  num_samples: 32
  keep: 32
  problems: val
  tol: 1.0e-6
  max_points: 3200
  max_graphs: 1024
