_target_: lightning.Trainer
accelerator: auto
devices: 1
max_epochs: 10
log_every_n_steps: 10
enable_model_summary: false
deterministic: false
