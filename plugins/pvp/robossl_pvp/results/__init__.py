"""The chapter 5 claims robossl-pvp tests (``claims.yaml``) and their recorded measurements
(``records/``, written by ``robossl claims record <run dir>``)."""
