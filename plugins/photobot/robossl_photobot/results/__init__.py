"""The chapter 6 claims robossl-photobot tests (``claims.yaml``) and their recorded
measurements (``records/``, written by ``robossl claims record <run dir>``)."""
