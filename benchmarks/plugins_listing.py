"""Cost of `robossl plugins list` next to `python -c "import torch"`, measured in one run.

Listing must read entry-point metadata only; the issue asks for well under half the cost of
importing torch. Each command is a fresh interpreter, timed over several repeats (median).

    python benchmarks/plugins_listing.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "python -c pass (interpreter start)": [sys.executable, "-c", "pass"],
    'python -c "import torch"': [sys.executable, "-c", "import torch"],
    "robossl plugins list": [sys.executable, "-m", "robossl.cli", "plugins", "list"],
    "robossl plugins list --json": [
        sys.executable,
        "-m",
        "robossl.cli",
        "plugins",
        "list",
        "--json",
    ],
}


def median_seconds(command: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    results = {name: median_seconds(cmd, args.repeats) for name, cmd in COMMANDS.items()}
    torch_s = results['python -c "import torch"']
    print(f"{'command':40s} {'median s':>9s} {'vs import torch':>16s}")
    for name, seconds in results.items():
        print(f"{name:40s} {seconds:9.3f} {seconds / torch_s:15.2f}x")


if __name__ == "__main__":
    main()
