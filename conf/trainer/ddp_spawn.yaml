# DDP with processes spawned from the run (works on CPU: trainer.devices=2 accelerator=cpu).
defaults:
  - default
accelerator: cpu
strategy: ddp_spawn
devices: 2
