"""The chapter 3 claims robossl-ssm tests (``claims.yaml``) and their recorded measurements
(``records/``, written by ``robossl claims record <run dir>``)."""
