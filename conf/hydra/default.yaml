# Run dirs carry microsecond stamps, so runs started in the same second never collide;
# sweep jobs get their job number as subdir. Jobs never chdir: paths come from paths.*.
run:
  dir: ${paths.output_root}/runs/${now:%Y-%m-%d_%H-%M-%S-%f}
sweep:
  dir: ${paths.output_root}/multirun/${now:%Y-%m-%d_%H-%M-%S-%f}
  subdir: ${hydra.job.num}
job:
  name: robossl
  chdir: false
  env_set:
    MUJOCO_GL: ${oc.env:MUJOCO_GL,egl}
# Lightning brings its own console handler; route its records through Hydra's handlers once.
# Import-time notes of the rendering stack (PyOpenGL's accelerate module, dm_control's absl
# lines on MUJOCO_GL and MuJoCo's version) say nothing about the run: warnings only.
job_logging:
  loggers:
    absl:
      level: WARNING
    OpenGL:
      level: WARNING
    lightning.pytorch:
      level: INFO
      handlers: [console, file]
      propagate: false
