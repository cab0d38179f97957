"""Hydra config groups of robossl-ssm (found through the robossl.configs entry point)."""
