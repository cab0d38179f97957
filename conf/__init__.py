"""The core Hydra config tree (package data, found as pkg://robossl.conf)."""
