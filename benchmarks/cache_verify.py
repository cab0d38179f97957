"""What checking a dataset cache entry by content costs, on the largest entry the experiments write.

    python benchmarks/cache_verify.py
    python benchmarks/cache_verify.py --experiments ggik/quick ssm/quick --repeats 3

Every call of :func:`robossl.cache.get_or_build` hashes every file of its entry (sha256),
so a block of zeros inside a file is seen; before issue 18 the GGIK cache checked sizes
only. For each experiment, its real datamodule builds its real entry at two small sizes
into a temporary cache; the entry's bytes grow linearly with the number of items, which
gives the size of the experiment's full entry. An entry of the largest size is then made
(random bytes: sha256 costs the same whatever they are) and a ``get_or_build`` call on it
is timed, beside the baseline without content verification: the stat of every file and
the read of the manifest, which is all a size-only check did.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

from robossl.benchmarking import best_time

#: The dataset key that sets the number of items, and two small values to build it at.
SIZE_KEYS = {"ggik.ik_problems": ("num_train", 2000, 4000), "ssm.rollouts": ("num_episodes", 4, 8)}
DEFAULT = ["ggik/quick", "ggik/multi_robot", "ggik/generalization", "ssm/quick", "ssm/pushing"]


def entry_bytes(folder: Path) -> int:
    """Bytes of every file of the cache entries in ``folder`` (manifests included)."""
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file() and p.suffix != ".lock")


def built_size(dataset: dict, simulator: object, items: int, key: str) -> int:
    """Bytes of the real cache entry of ``dataset`` with ``key`` set to ``items``."""
    from robossl.build import build

    with tempfile.TemporaryDirectory(prefix="cache-verify-") as tmp:
        node = {**dataset, key: items}
        module = build(
            "dataset", node, "dataset", {"seed": 0, "cache_dir": tmp, "simulator": simulator}
        )
        module.prepare_data()
        return entry_bytes(Path(tmp))


def full_size(experiment: str) -> tuple[str, int, int] | None:
    """``(dataset name, items, bytes)`` of the experiment's full cache entry (None: no cache)."""
    from omegaconf import OmegaConf

    from robossl.build import simulator_factory
    from robossl.testing import compose_config

    cfg = compose_config(f"experiment={experiment}")
    dataset = OmegaConf.to_container(cfg.dataset, resolve=True)
    if dataset["name"] not in SIZE_KEYS:
        return None
    key, small, large = SIZE_KEYS[dataset["name"]]
    simulator = simulator_factory(cfg.simulator) if cfg.get("simulator") else None
    a, b = (built_size(dataset, simulator, n, key) for n in (small, large))
    per_item = (b - a) / (large - small)
    return dataset["name"], dataset[key], round(a + per_item * (dataset[key] - small))


def timed_calls(size: int, repeats: int) -> tuple[float, float]:
    """Seconds of ``get_or_build`` on an existing entry of ``size`` bytes, and of the
    stat-and-manifest baseline on the same entry."""
    from robossl.cache import MANIFEST, get_or_build

    def write(folder: Path) -> None:
        with (folder / "data.bin").open("wb") as f:
            for start in range(0, size, 64 << 20):
                f.write(os.urandom(min(64 << 20, size - start)))

    with tempfile.TemporaryDirectory(prefix="cache-verify-") as tmp:
        entry = get_or_build(tmp, "bench", {"size": size}, "1", write)

        def baseline() -> None:
            manifest = json.loads((entry / MANIFEST).read_text())
            for rel, want in manifest["files"].items():
                assert (entry / rel).stat().st_size == want["size"]

        verified = best_time(
            lambda: get_or_build(tmp, "bench", {"size": size}, "1", write), repeats
        )
        return verified, best_time(baseline, repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--experiments", nargs="+", default=DEFAULT)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    sizes = []
    for experiment in args.experiments:
        found = full_size(experiment)
        if found is None:
            print(f"{experiment:24s} no cached dataset")
            continue
        name, items, size = found
        print(f"{experiment:24s} {name:18s} {items:>9,d} items  {size / 1e9:7.3f} GB")
        sizes.append((size, experiment))
    size, experiment = max(sizes)
    verified, baseline = timed_calls(size, args.repeats)
    print(
        f"largest entry: {experiment}, {size / 1e9:.3f} GB; get_or_build on it: "
        f"{verified:.3f} s verified by content (sha256, {size / 1e9 / verified:.2f} GB/s) vs "
        f"{baseline * 1e3:.3f} ms without content verification (stat + manifest)"
    )


if __name__ == "__main__":
    main()
