# CPU-sized accuracy.yaml for ggik/quick: 200 goals per robot. Same key (`accuracy`), so the
# metrics read eval/accuracy/... either way; select one of the two, not both.
accuracy:
  name: ggik.accuracy
  robots: null
  num_problems: 200
  num_samples: 32
  keep: 32
  problems: val
  pos_tol_mm: 1.0
  rot_tol_deg: 1.0
  baseline_random: true
  max_graphs: 1024
