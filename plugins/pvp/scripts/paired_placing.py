"""Placing runs compared on the same picks: success with intervals, and the paired sign test.

Runs of one seed score their models on the same held-out picks (``pvp.placing`` draws them
from the run seed), so a policy and its baselines can be compared pick by pick. This reads
each run's ``pvp.placing/placing.csv``, keeps the picks every run has, and prints per run
its successes with the exact 95 % interval, then for each pair of runs the picks only one
of them placed and the exact two-sided sign test over those.

    .venv/bin/python plugins/pvp/scripts/paired_placing.py <run dir> <run dir> [...]
"""

from __future__ import annotations

import argparse
import csv
import itertools
from pathlib import Path

from robossl.errors import ConfigError
from robossl.stats import binomial_interval, sign_test


def placed_by_seed(run: Path) -> dict[int, bool]:
    table = run / "pvp.placing" / "placing.csv"
    if not table.is_file():
        raise ConfigError(f"{run} has no pvp.placing/placing.csv: is it a pvp.placing run?")
    with table.open() as f:
        return {int(row["seed"]): row["success"] == "True" for row in csv.DictReader(f)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    args = parser.parse_args()
    try:
        placed = {run: placed_by_seed(run) for run in args.runs}
    except ConfigError as exc:
        parser.exit(2, f"paired_placing.py: {exc}\n")
    common = sorted(set.intersection(*(set(p) for p in placed.values())))
    print(f"{len(common)} picks common to {len(placed)} runs")
    print("| run | placed | 95 % interval |")
    print("| --- | --- | --- |")
    for run, by_seed in placed.items():
        k = sum(by_seed[s] for s in common)
        low, high = binomial_interval(k, len(common))
        print(f"| {run.name} | {k}/{len(common)} | {100 * low:.0f}-{100 * high:.0f} % |")
    print("| pair | only the first placed | only the second | both / neither | sign test p |")
    print("| --- | --- | --- | --- | --- |")
    for a, b in itertools.combinations(placed, 2):
        test = sign_test(
            [float(placed[a][s]) for s in common], [float(placed[b][s]) for s in common]
        )
        print(
            f"| {a.name} vs {b.name} | {test.b_lower} | {test.a_lower} | {test.ties} | "
            f"{test.p:.2g} |"
        )


if __name__ == "__main__":
    main()
