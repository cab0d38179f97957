"""Issue 21's goal for the learned dense descriptors, measured in one command.

Runs ``photobot.view_match`` once with two matchers on the same pairs, the dense matcher and
the semantic oracle (``experiment=photobot/paper``'s varied studios, 8 steps). Then prints,
per pair, the keypoint error of the suggestion-only view and of each final photo; how many
presets end below the suggestion-only view (the goal: at least 3 of 4); the paired sign test
over pairs (final < initial); and the ratio of the mean final error to the oracle's on the
same pairs with the sign test between them (the goal: within 2x). The rows of each matcher
are read by the CSV's ``matcher`` column, so the oracle's rows can never be read as the
learned matcher's. ``--oracle`` passes extra overrides to the run (a noisier oracle's
settings, e.g. ``evaluators.photobot.view_match.study.oracle_noise_px=3``).

    python plugins/photobot/scripts/dense_goal.py --dense-weights RUN/checkpoints/last.ckpt
    python plugins/photobot/scripts/dense_goal.py --compare OUT   # an earlier run, no new run
    python plugins/photobot/scripts/dense_goal.py --matcher dense_privileged --dense-weights ...
    python plugins/photobot/scripts/dense_goal.py --compare OUT --matcher dense_privileged \
        --against OTHER_OUT:dense          # the two matchers, paired on the same pairs
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

from scipy.stats import binomtest


def read(run: str, matcher: str) -> dict[str, dict[str, float]]:
    """pair -> {"initial": px, "final": px, "initial_m": ..., "final_deg": ...,
    "final_iou": ...} of ``matcher``'s rows, from a run dir or its CSV."""
    path = Path(run)
    if path.is_dir():
        found = sorted(path.rglob("view_match.csv"))
        if not found:
            raise SystemExit(f"{run}: no view_match.csv below it (was photobot.view_match run?)")
        path = found[0]
    errors: dict[str, dict[str, float]] = defaultdict(dict)
    with path.open() as handle:
        for row in csv.DictReader(handle):
            if row["matcher"] != matcher:
                continue
            photo = "initial" if row["photo"].startswith("initial") else "final"
            errors[row["pair"]][photo] = float(row["keypoint_error_px"])
            errors[row["pair"]][f"{photo}_m"] = float(row["pose_error_m"])
            errors[row["pair"]][f"{photo}_deg"] = float(row["pose_error_deg"])
            errors[row["pair"]][f"{photo}_iou"] = float(row["layout_iou"])
    if not errors:
        raise SystemExit(f"{path}: no rows of the {matcher!r} matcher")
    return dict(errors)


def sign_test(wins: int, losses: int) -> float:
    """Two-sided sign-test p-value (ties dropped); 1.0 with no untied pair."""
    n = wins + losses
    return binomtest(wins, n, 0.5).pvalue if n else 1.0


def view_match(out: Path, seed: int, pairs: int, matcher: str, *overrides: str) -> Path:
    """One ``photobot.view_match`` run of ``experiment=photobot/paper`` (its varied studios,
    8 steps, no training) with ``matcher`` (``dense`` or ``dense_privileged``) and the
    oracle, into ``out``."""
    robossl = Path(sys.executable).with_name("robossl")
    evaluator = "evaluators.photobot.view_match"
    args = [
        str(robossl),
        "experiment=photobot/paper",
        "evaluators=[photobot_view_match]",
        f"seed={seed}",
        f"{evaluator}.study.num_pairs={pairs}",
        f"{evaluator}.matchers=[{matcher},oracle]",
        *overrides,
        f"hydra.run.dir={out}",
    ]
    print("$", " ".join(args[1:]), flush=True)
    subprocess.run(args, check=True)
    return out


def compare(run: Path, matcher: str = "dense") -> None:
    """Print the goal's numbers of ``run``'s ``matcher`` against its oracle."""
    errors = read(str(run), matcher)
    other = read(str(run), "oracle")
    print("| pair | photo | keypoint error px | pose error m / deg | layout IoU |")
    print("| --- | --- | --- | --- | --- |")
    for pair, e in errors.items():
        rows = [("suggestion only", e, "initial"), ("learned, final", e, "final")]
        if pair in other:
            rows.append(("oracle, final", other[pair], "final"))
        for label, source, key in rows:
            print(
                f"| {pair} | {label} | {source[key]:.2f} | {source[key + '_m']:.3f} / "
                f"{source[key + '_deg']:.1f} | {source[key + '_iou']:.2f} |"
            )
    unscored = [p for p, e in errors.items() if e["initial"] != e["initial"]]  # NaN
    if unscored:
        print(f"left out, no keypoint of the scene inside the reference: {', '.join(unscored)}")
        errors = {p: e for p, e in errors.items() if p not in unscored}
    by_preset: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for pair, e in errors.items():
        by_preset[pair.split("/")[0]].append((e["initial"], e["final"]))
    below = [p for p, v in by_preset.items() if sum(f for _, f in v) < sum(i for i, _ in v)]
    print(
        f"\npresets whose mean final error is below the suggestion-only view's: {len(below)} "
        f"of {len(by_preset)} ({', '.join(sorted(below)) or 'none'})"
    )
    wins = sum(e["final"] < e["initial"] for e in errors.values())
    losses = sum(e["final"] > e["initial"] for e in errors.values())
    mean_i = sum(e["initial"] for e in errors.values()) / len(errors)
    mean_f = sum(e["final"] for e in errors.values()) / len(errors)
    print(
        f"mean initial {mean_i:.2f} px, mean final {mean_f:.2f} px; pairs improved {wins}, "
        f"worsened {losses}, tied {len(errors) - wins - losses}; sign test "
        f"p = {sign_test(wins, losses):.3g}"
    )
    shared = [p for p in errors if p in other]
    if not shared:
        raise SystemExit("the two matchers scored no pair in common")
    mine = sum(errors[p]["final"] for p in shared) / len(shared)
    theirs = sum(other[p]["final"] for p in shared) / len(shared)
    better = sum(errors[p]["final"] < other[p]["final"] for p in shared)
    worse = sum(errors[p]["final"] > other[p]["final"] for p in shared)
    print(
        f"against the oracle: mean final {mine:.2f} vs {theirs:.2f} px on {len(shared)} shared "
        f"pairs, ratio {mine / theirs:.2f}; learned better on {better}, worse on {worse}; "
        f"sign test p = {sign_test(better, worse):.3g}"
    )


def against(run: Path, matcher: str, other: str) -> None:
    """Print ``run``'s ``matcher`` against another run's matcher (``OTHER_RUN:MATCHER``) on
    the pairs both scored: final keypoint errors, the sign test over pairs, and per group
    (people presets, object presets)."""
    other_run, _, other_matcher = other.rpartition(":")
    if not other_run:
        raise SystemExit(f"--against {other}: give RUN:MATCHER, e.g. outputs/dense_goal:dense")
    mine, theirs = read(str(run), matcher), read(other_run, other_matcher)
    shared = [p for p in mine if p in theirs and mine[p]["initial"] == theirs[p]["initial"]]
    if not shared:
        raise SystemExit(f"{run} and {other_run} scored no pair in common (same seed and size?)")
    groups = {
        "all": shared,
        "people": [p for p in shared if "human" in p],
        "objects": [p for p in shared if "human" not in p],
    }
    for name, chosen in groups.items():
        better = sum(mine[p]["final"] < theirs[p]["final"] for p in chosen)
        worse = sum(mine[p]["final"] > theirs[p]["final"] for p in chosen)
        mean = [sum(d[p]["final"] for p in chosen) / max(len(chosen), 1) for d in (mine, theirs)]
        print(
            f"{name}: {matcher} {mean[0]:.2f} px against {other_matcher} {mean[1]:.2f} px on "
            f"{len(chosen)} pairs; better on {better}, worse on {worse}; sign test "
            f"p = {sign_test(better, worse):.3g}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dense-weights", default="shipped", help="shipped or a checkpoint")
    parser.add_argument(
        "--matcher",
        choices=("dense", "dense_privileged"),
        default="dense",
        help="dense_privileged for weights trained with dataset.cross_instance_pairs",
    )
    parser.add_argument("--seed", type=int, default=0, help="run seed: draws the pairs")
    parser.add_argument("--pairs", type=int, default=8, help="pairs (cycling the 4 presets)")
    parser.add_argument("--out", type=Path, default=Path("outputs/dense_goal"))
    parser.add_argument("--oracle", nargs="*", default=[], help="extra overrides of the run")
    parser.add_argument("--compare", type=Path, default=None, metavar="RUN", help="no new run")
    parser.add_argument(
        "--against",
        default=None,
        metavar="RUN:MATCHER",
        help="with --compare: pair its matcher with another run's on the same pairs",
    )
    args = parser.parse_args()
    if args.compare:
        compare(args.compare, args.matcher)
        if args.against:
            print()
            against(args.compare, args.matcher, args.against)
        return
    weights = f"evaluators.photobot.view_match.study.dense_weights={args.dense_weights}"
    run = view_match(args.out, args.seed, args.pairs, args.matcher, weights, *args.oracle)
    compare(run, args.matcher)


if __name__ == "__main__":
    main()
