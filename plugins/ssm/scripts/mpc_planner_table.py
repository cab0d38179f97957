"""Which part of the latent MPC fails: one table of planners on the same clean trials.

Reads the ``ssm.mpc/episodes.csv`` of the runs that ``mpc_planner_table.sh`` makes (one
planner each, the same checkpoint, trials and seeds) and prints, per planner: the mean cost, the
trials cheaper than u = 0 from the same start with the exact two-sided sign test, the trials
that end within ``--within`` rad of the goal with their Clopper-Pearson interval, and the mean
final error. The u = 0 row is the same in every run (it is the simulator alone).

    python plugins/ssm/scripts/mpc_planner_table.py RUN_DIR [RUN_DIR ...] [--within 0.3]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import yaml

from robossl.stats import binomial_interval, sign_test


def _episodes(run: Path) -> list[dict[str, str]]:
    path = run / "ssm.mpc" / "episodes.csv"
    if not path.is_file():
        sys.exit(f"{run}: no ssm.mpc/episodes.csv; run the planner's command of the script first")
    with path.open() as f:
        return list(csv.DictReader(f))


def _planner(run: Path) -> str:
    """The planner and its sizes, as the run's config set them."""
    node = yaml.safe_load((run / ".hydra" / "config.yaml").read_text())["evaluators"]["ssm"]["mpc"]
    planner = node["planner"]
    if planner == "qp":
        return "qp, line search" if node["line_search"] else "qp (eq. 3.28)"
    return f"{planner} ({node['cem_samples']} x {node['max_iters']})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--within", type=float, default=0.3, help="goal radius, rad")
    args = parser.parse_args(argv)
    print(
        f"| planner | weighting | cost | cheaper than u = 0 | sign test p | "
        f"within {args.within} rad | 95% interval | final error (rad) |"
    )
    print("| --- | --- | --: | --: | --: | --: | --- | --: |")
    zero_row = None
    for run in args.runs:
        rows = _episodes(run)
        zero = {r["trial"]: r for r in rows if r["weighting"] == "zero_control"}
        for weighting in sorted({r["weighting"] for r in rows} - {"zero_control"}):
            mine = sorted(
                (r for r in rows if r["weighting"] == weighting and r["setting"] == "No0_D0"),
                key=lambda r: int(r["trial"]),
            )
            cost = [float(r["cost"]) for r in mine]
            base = [float(zero[r["trial"]]["cost"]) for r in mine]
            final = [float(r["final_error"]) for r in mine]
            test = sign_test(cost, base)
            near = sum(f <= args.within for f in final)
            low, high = binomial_interval(near, len(final))
            print(
                f"| {_planner(run)} | {weighting} | {sum(cost) / len(cost):.1f} | "
                f"{test.a_lower} of {len(cost)} | {test.p:.3f} | {near} of {len(final)} | "
                f"{low:.2f}-{high:.2f} | {sum(final) / len(final):.2f} |"
            )
        finals = [float(r["final_error"]) for r in zero.values()]
        zero_row = (
            f"| u = 0 throughout | - | "
            f"{sum(float(r['cost']) for r in zero.values()) / len(zero):.1f} | | | "
            f"{sum(f <= args.within for f in finals)} of {len(finals)} | | "
            f"{sum(finals) / len(finals):.2f} |"
        )
    print(zero_row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
