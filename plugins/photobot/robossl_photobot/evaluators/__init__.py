"""Evaluators of chapter 6 (section 6.4), one module per experiment.

- :mod:`~robossl_photobot.evaluators.suggestion`: reference retrieval, recall@3 with and
  without re-ranking (section 6.3.2).
"""
