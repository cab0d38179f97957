"""Claims: what the dissertation claims, what we measured, and the verdict a rule gives.

Plugins declare their chapter's claims (:mod:`robossl.claims.declared`), runs are extracted
into committed records (:mod:`robossl.claims.records`), rules decide verdicts with their test
(:mod:`robossl.claims.rules`), and ``robossl claims`` prints the table and keeps the docs'
generated blocks in step (:mod:`robossl.claims.table`).
"""

from robossl.claims.declared import Claim, PluginClaims, installed_claims, load_claims
from robossl.claims.rules import VERDICTS, Outcome

__all__ = ["VERDICTS", "Claim", "Outcome", "PluginClaims", "installed_claims", "load_claims"]
