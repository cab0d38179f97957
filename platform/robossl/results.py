"""A run's results on disk: ``metrics.json`` and ``results.md``, written atomically."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (never half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_results(
    output_dir: Path, cfg: Any, metrics: Mapping[str, float], failed: Iterable[str] = ()
) -> None:
    """``metrics.json`` (flat floats, NaN as null) and a Markdown summary of the run."""
    clean = {k: (v if math.isfinite(v) else None) for k, v in sorted(metrics.items())}
    atomic_write_text(output_dir / "metrics.json", json.dumps(clean, indent=2) + "\n")
    atomic_write_text(output_dir / "results.md", _markdown(output_dir, cfg, clean, list(failed)))


def _markdown(output_dir: Path, cfg: Any, metrics: Mapping[str, Any], failed: list[str]) -> str:
    overrides = _overrides(output_dir)
    lines = [f"# Results of {output_dir}", ""]
    lines += ["Command:", "", "```", " ".join(["robossl", *overrides]), "```", ""]
    if failed:
        lines += [f"Failed evaluators: {', '.join(failed)} (see `<evaluator>/error.txt`).", ""]
    lines += ["| metric | value |", "| --- | --- |"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in metrics.items()]
    return "\n".join(lines) + "\n"


def _overrides(output_dir: Path) -> list[str]:
    path = output_dir / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return []
    import yaml

    return [str(o) for o in yaml.safe_load(path.read_text(encoding="utf-8")) or []]


def _fmt(value: Any) -> str:
    return "nan" if value is None else f"{value:.6g}"


def flat_hparams(cfg: Any) -> dict[str, Any]:
    """The run config as flat ``a/b/c`` scalars for TensorBoard's hparams view."""
    from omegaconf import OmegaConf

    tree = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    tree.pop("hydra", None)
    tree.pop("paths", None)
    flat: dict[str, Any] = {}

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, Mapping):
            for key, value in node.items():
                walk(value, f"{prefix}{key}/")
        elif isinstance(node, list):
            flat[prefix[:-1]] = str(node)
        elif node is None or isinstance(node, bool | int | float | str):
            flat[prefix[:-1]] = "null" if node is None else node

    walk(tree, "")
    return flat


def log_hparams(writer: Any, params: Mapping[str, Any], metrics: Mapping[str, float]) -> None:
    """Write TensorBoard's hparams session of the run, linked to its final metrics.

    The metric scalars themselves are already in the event files (logged during training
    and by the evaluators), so only the hparams summaries are added here.
    """
    from torch.utils.tensorboard.summary import hparams

    finite = {k: v for k, v in metrics.items() if math.isfinite(v)}
    file_writer = writer._get_file_writer()  # reopens it: Lightning closes the writer after fit
    for summary in hparams(dict(params), finite):
        file_writer.add_summary(summary)
    writer.flush()
