"""Score any ``photobot.dense`` checkpoint on the same held-out pairs: within one scene and
across the privileged cross-instance pairs' two scenes.

A self-supervised run logs no cross-scene error of its own (its datamodule has no cross
pairs), so its descriptors are compared with the privileged ones here, on the held-out pairs
of ``experiment=photobot/dense_privileged`` (render seed 1001, 8 scenes and 8 scene pairs,
from the dataset cache; rendered on first use). Prints the validation metrics, among them
``val/match_error_px`` and ``val/cross_match_error_px``: the median pixel error of each
held-out match's nearest descriptor in the other view.

    python plugins/photobot/scripts/dense_validate.py RUN/checkpoints/last.ckpt [...]
"""

from __future__ import annotations

import argparse
import inspect
import os

import lightning as L
import torch

from robossl.checkpoints import read_checkpoint
from robossl_photobot.dense.model import DenseModel
from robossl_photobot.dense.views import MultiViewRenders


def validate(path: str, cross_pairs: int, cache_dir: str, **sizes) -> dict[str, float]:
    """The validation metrics of the checkpoint at ``path`` (run seed 0's held-out pairs);
    ``sizes`` override ``photobot.views``' defaults (the tests' small renders)."""
    data = read_checkpoint(path)
    accepted = inspect.signature(DenseModel).parameters
    model = DenseModel(**{k: v for k, v in data["hyper_parameters"].items() if k in accepted})
    model.load_state_dict(data["state_dict"])
    views = MultiViewRenders(cross_instance_pairs=cross_pairs, cache_dir=cache_dir, seed=0, **sizes)
    trainer = L.Trainer(logger=False, enable_progress_bar=False, enable_checkpointing=False)
    return trainer.validate(model, views, verbose=False)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", help="photobot.dense checkpoints")
    parser.add_argument("--cross-pairs", type=int, default=40, help="as dense_privileged's")
    parser.add_argument("--cache-dir", default=os.environ.get("ROBOSSL_CACHE", "data/cache"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    keys = ("val/match_error_px", "val/cross_match_error_px", "val/loss")
    print("| checkpoint | " + " | ".join(keys) + " |")
    print("| --- |" + " --: |" * len(keys))
    for path in args.checkpoints:
        metrics = validate(path, args.cross_pairs, args.cache_dir)
        print(
            f"| {path} | " + " | ".join(f"{metrics.get(k, float('nan')):.2f}" for k in keys) + " |"
        )


if __name__ == "__main__":
    main()
