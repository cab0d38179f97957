"""Hydra config groups of robossl-photobot (simulator/, evaluators/, experiment/photobot/)."""
