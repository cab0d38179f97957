"""``robossl resume RUN_DIR``: continue an interrupted run in its own dir from ``last.ckpt``."""

from __future__ import annotations

import argparse
from pathlib import Path

from robossl.rundir import RunDir


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="robossl resume", description=__doc__)
    parser.add_argument("run_dir", type=Path, help="the interrupted run's dir")
    parser.add_argument("overrides", nargs="*", help="extra overrides, e.g. trainer.max_epochs=50")
    args = parser.parse_args(argv)
    rundir = RunDir(args.run_dir.resolve())
    overrides = rundir.resume_overrides(args.overrides)
    if rundir.is_finished() and not args.overrides:
        print(
            f"robossl resume: {rundir.path} has finished (its metrics.json is written); nothing "
            f"to resume, nothing changed. To train it longer: `robossl resume {rundir.path} "
            f"trainer.max_epochs=<more>`."
        )
        return 0
    from robossl.cli import main as cli_main

    code = cli_main(overrides)
    return code if isinstance(code, int) else 0
