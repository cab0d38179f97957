"""Fig 5.7 under two pad contact settings, compared on the cycles both ran.

Runs of ``pvp.collection`` with the same ``seed`` share their scenes and per-cycle draws, so
run ``r``, cycle ``k`` of one contact setting starts like run ``r``, cycle ``k`` of another.
This reads two ``collection_cycles.csv`` files, keeps the (run, cycle) slots both hold and
prints, per CCG x TR setting, interventions and kept demos under each contact, then an exact
sign test of interventions per (setting, run) across the two contacts.

    python plugins/pvp/scripts/contact_pairs.py <a>/collection/collection_cycles.csv \
        <b>/collection/collection_cycles.csv
"""

from __future__ import annotations

import csv
import sys

from robossl.stats import sign_test

SETTINGS = ("naive", "tr", "ccg", "ccg_tr")


def _rows(path: str) -> dict:
    with open(path) as f:
        return {(r["setting"], int(r["run"]), int(r["cycle"])): r for r in csv.DictReader(f)}


def compare(path_a: str, path_b: str) -> list[str]:
    a, b = _rows(path_a), _rows(path_b)
    common = sorted(set(a) & set(b))
    name_a, name_b = a[common[0]]["contact"], b[common[0]]["contact"]
    lines = [f"{len(common)} common cycles; per setting: interventions, kept ({name_a} | {name_b})"]
    pairs_a, pairs_b = [], []
    for setting in SETTINGS:
        slots = [s for s in common if s[0] == setting]
        counts = []
        for rows in (a, b):
            interventions = sum(rows[s]["outcome"] == "intervention" for s in slots)
            kept = sum(rows[s]["outcome"] == "kept" for s in slots)
            counts.append(f"{interventions} int., {kept} kept")
        lines.append(f"  {setting}: {counts[0]} | {counts[1]}")
        for run in sorted({s[1] for s in slots}):
            mine = [s for s in slots if s[1] == run]
            pairs_a.append(sum(a[s]["outcome"] == "intervention" for s in mine))
            pairs_b.append(sum(b[s]["outcome"] == "intervention" for s in mine))
    test = sign_test(pairs_a, pairs_b)
    lines.append(f"interventions per (setting, run), {name_a} vs {name_b}: {test}")
    return lines


if __name__ == "__main__":
    print("\n".join(compare(sys.argv[1], sys.argv[2])))
