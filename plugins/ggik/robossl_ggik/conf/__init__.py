"""Hydra config groups of robossl-ggik (found through the robossl.configs entry point)."""
