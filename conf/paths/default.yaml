# Where runs and cached data go. Environment variables override the defaults.
output_root: ${oc.env:ROBOSSL_OUTPUTS,outputs}
cache_dir: ${oc.env:ROBOSSL_CACHE,data/cache}
# This run's own directory (Hydra's run dir, or the sweep job's subdir).
output_dir: ${hydra:runtime.output_dir}
