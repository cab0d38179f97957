# TensorBoard event files in <run dir>/tensorboard/ (scalars, images, figures, hparams).
_target_: robossl.tensorboard.RunLogger
name: tensorboard
version: ""
default_hp_metric: false
