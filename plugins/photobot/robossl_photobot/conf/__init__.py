"""Hydra config groups of robossl-photobot (model/, dataset/, simulator/, evaluators/,
experiment/photobot/)."""
