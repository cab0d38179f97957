"""The chapter 4 claims robossl-ggik tests (``claims.yaml``) and their recorded measurements
(``records/``, written by ``robossl claims record <run dir>``)."""
