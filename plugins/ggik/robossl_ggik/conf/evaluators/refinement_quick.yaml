# CPU-sized refinement.yaml for ggik/quick: 100 goals. Same key (`refinement`); select one.
refinement:
  name: ggik.refinement
  robots: null
  num_problems: 100
  num_samples: 32
  keep: 32
  local_iters: 100
  problems: val
  pos_tol_mm: 1.0
  rot_tol_deg: 1.0
  max_graphs: 1024
