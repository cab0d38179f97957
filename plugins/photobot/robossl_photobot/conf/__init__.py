"""Hydra config groups of robossl-photobot (simulator/, dataset/, evaluators/, experiment/photobot/)."""
