"""Compare ``photobot.view_match`` runs: the learned matcher's final photo against the
suggestion-only view and against a reference matcher (the oracle), per pair and preset.

Reads each run's ``view_match/view_match.csv`` (or a CSV path) and prints, for the first
run, the keypoint error of the initial view and the final photo per pair, how many presets
end below the initial view, the paired sign test over pairs (final < initial) with its
two-sided p-value, and, with ``--against RUN``, the ratio of the mean final errors and the
sign test against that run on the same pairs (the runs must share their seed and pairs).

    python plugins/photobot/scripts/compare_view_match.py RUN_DENSE --against RUN_ORACLE
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

from scipy.stats import binomtest


def read(run: str) -> dict[str, dict[str, float]]:
    """pair -> {"initial": px, "final": px} from a run dir or its CSV."""
    path = Path(run)
    if path.is_dir():
        found = sorted(path.rglob("view_match.csv"))
        if not found:
            raise SystemExit(f"{run}: no view_match.csv below it (was photobot.view_match run?)")
        path = found[0]
    errors: dict[str, dict[str, float]] = defaultdict(dict)
    with path.open() as handle:
        for row in csv.DictReader(handle):
            photo = "initial" if row["photo"].startswith("initial") else "final"
            errors[row["pair"]][photo] = float(row["keypoint_error_px"])
    return dict(errors)


def sign_test(wins: int, losses: int) -> float:
    """Two-sided sign-test p-value (ties dropped); 1.0 with no untied pair."""
    n = wins + losses
    return binomtest(wins, n, 0.5).pvalue if n else 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="the matcher's view_match run dir (or CSV)")
    parser.add_argument("--against", default=None, help="a reference run on the same pairs")
    args = parser.parse_args()
    errors = read(args.run)
    print("| pair | initial (suggestion only) px | final px |")
    print("| --- | --- | --- |")
    for pair, e in errors.items():
        print(f"| {pair} | {e['initial']:.2f} | {e['final']:.2f} |")
    by_preset: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for pair, e in errors.items():
        by_preset[pair.split("/")[0]].append((e["initial"], e["final"]))
    below = [p for p, v in by_preset.items() if sum(f for _, f in v) < sum(i for i, _ in v)]
    print(
        f"\npresets whose mean final error is below the initial view's: {len(below)} of "
        f"{len(by_preset)} ({', '.join(sorted(below)) or 'none'})"
    )
    wins = sum(e["final"] < e["initial"] for e in errors.values())
    losses = sum(e["final"] > e["initial"] for e in errors.values())
    mean_i = sum(e["initial"] for e in errors.values()) / len(errors)
    mean_f = sum(e["final"] for e in errors.values()) / len(errors)
    print(
        f"mean initial {mean_i:.2f} px, mean final {mean_f:.2f} px; pairs improved "
        f"{wins}, worsened {losses}, tied {len(errors) - wins - losses}; sign test "
        f"p = {sign_test(wins, losses):.3g}"
    )
    if args.against:
        other = read(args.against)
        shared = [p for p in errors if p in other]
        if not shared:
            raise SystemExit("the runs share no pair: run both with the same seed and pairs")
        mine = sum(errors[p]["final"] for p in shared) / len(shared)
        theirs = sum(other[p]["final"] for p in shared) / len(shared)
        better = sum(errors[p]["final"] < other[p]["final"] for p in shared)
        worse = sum(errors[p]["final"] > other[p]["final"] for p in shared)
        print(
            f"against {args.against}: mean final {mine:.2f} vs {theirs:.2f} px on "
            f"{len(shared)} shared pairs, ratio {mine / theirs:.2f}; this run better on "
            f"{better}, worse on {worse}; sign test p = {sign_test(better, worse):.3g}"
        )


if __name__ == "__main__":
    main()
