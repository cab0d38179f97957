"""Evaluators of chapter 3: prediction quality, latent maps, latent MPC, object regression.

Each evaluator class is an entry point of group ``robossl.evaluators``; this package holds the
small pieces they share (held-out batches, tables written as CSV and Markdown, figures).
"""

from __future__ import annotations

import csv
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import torch

from robossl.errors import ConfigError

__all__ = ["heldout_batches", "key", "require", "weighting_modes", "write_table"]


def require(ctx, *, model: bool = True, datamodule: bool = True, what: str = "") -> None:
    """Fail clearly when the run lacks the model or data an evaluator needs."""
    if model and ctx.model is None:
        raise ConfigError(f"evaluator {ctx.key or what} needs a trained model (fit: true or ckpt)")
    if datamodule and ctx.datamodule is None:
        raise ConfigError(f"evaluator {ctx.key or what} needs a dataset (dataset=...)")


def heldout_batches(ctx, max_batches: int | None) -> Iterator[dict]:
    """Held-out batches on the model's device, at most ``max_batches``."""
    dm = ctx.datamodule
    if getattr(dm, "arrays", True) is None:
        dm.setup("test")
    device = next(ctx.model.parameters()).device
    for i, batch in enumerate(dm.test_dataloader()):
        if max_batches is not None and i >= max_batches:
            break
        yield {k: v.to(device) if torch.is_tensor(v) else v for k, v in batch.items()}


def weighting_modes(model, requested: Sequence[str] | None) -> list[tuple[str, bool | None]]:
    """``(label, heteroscedastic flag)`` pairs to evaluate.

    None evaluates the model as configured (label ``""``); a list such as
    ``["heteroscedastic", "homoscedastic"]`` evaluates one trained model both ways, the
    same-weights ablation of section 3.9.
    """
    if not requested:
        return [("", None)]
    valid = {"heteroscedastic": True, "homoscedastic": False}
    bad = [w for w in requested if w not in valid]
    if bad:
        raise ConfigError(f"weightings must be drawn from {sorted(valid)}, got {bad}")
    return [(w, valid[w]) for w in requested]


def key(*parts: str) -> str:
    """Join non-empty metric-name parts with '/'."""
    return "/".join(p for p in parts if p)


def write_table(rows: Sequence[Mapping], folder: Path, name: str, digits: int = 4) -> None:
    """Write ``rows`` (dicts with the same keys) as ``name.csv`` and ``name.md``."""
    if not rows:
        return
    cols = list(rows[0])
    with open(folder / f"{name}.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=cols)
        writer.writeheader()
        writer.writerows(rows)
    fmt = lambda v: f"{v:.{digits}g}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r[c]) for c in cols) + " |" for r in rows]
    (folder / f"{name}.md").write_text("\n".join(lines) + "\n")
