"""Hydra config groups of robossl-pvp (simulator, dataset, model, evaluators, experiment/pvp)."""
