# Distributed data parallel. Under Slurm (srun) or torchrun Lightning reads the ranks from the
# environment; set trainer.num_nodes and trainer.devices to the allocation, and give every rank
# the same run dir (hydra.run.dir=...) since each rank composes the config itself.
defaults:
  - default
strategy: ddp
devices: auto
num_nodes: 1
sync_batchnorm: true
