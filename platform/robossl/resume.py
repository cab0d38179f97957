"""``robossl resume RUN_DIR``: continue an interrupted run in its own dir from ``last.ckpt``."""

from __future__ import annotations

import argparse
from pathlib import Path

from robossl.errors import ConfigError


def resume_overrides(run_dir: Path, extra: list[str]) -> list[str]:
    """The run's own overrides plus ``ckpt=last`` and its run dir; ``extra`` wins."""
    overrides_file = run_dir / ".hydra" / "overrides.yaml"
    if not overrides_file.is_file():
        raise ConfigError(
            f"{run_dir} is not a robossl run dir (no .hydra/overrides.yaml). Give the folder that "
            f"a run printed as 'Results in ...'."
        )
    if not (run_dir / "checkpoints" / "last.ckpt").is_file():
        raise ConfigError(
            f"{run_dir} has no checkpoints/last.ckpt to resume from (the run stopped before its "
            f"first epoch ended). Start it again instead."
        )
    import yaml

    previous = yaml.safe_load(overrides_file.read_text(encoding="utf-8")) or []
    replaced = {o.split("=", 1)[0].lstrip("+~") for o in extra} | {"ckpt", "hydra.run.dir"}
    kept = [o for o in previous if o.split("=", 1)[0].lstrip("+~") not in replaced]
    return [*kept, "ckpt=last", f"hydra.run.dir={run_dir}", *extra]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="robossl resume", description=__doc__)
    parser.add_argument("run_dir", type=Path, help="the interrupted run's dir")
    parser.add_argument("overrides", nargs="*", help="extra overrides, e.g. trainer.max_epochs=50")
    args = parser.parse_args(argv)
    from robossl.cli import main as cli_main

    cli_main(resume_overrides(args.run_dir.resolve(), args.overrides))
    return 0
