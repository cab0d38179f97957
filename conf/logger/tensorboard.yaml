# TensorBoard event files in <run dir>/tensorboard/ (scalars, images, figures, hparams).
_target_: lightning.pytorch.loggers.TensorBoardLogger
name: tensorboard
version: ""
default_hp_metric: false
