"""The evaluator's toolkit: the contract, its randomness, tables, figures and model state.

An evaluator is a class whose instances are called as ``evaluator(ctx) -> {metric: float}``
(:class:`Evaluator`) and whose ``needs`` class attribute (:class:`Needs`) says which parts
of the run it reads; the runner checks those before training. The rules every evaluator
can rely on, and must keep:

- The core logs the returned metrics, once (``metrics.json``, ``results.md``, a Markdown
  table per evaluator and the hparams view in TensorBoard). An evaluator logs only what
  is not a returned metric: figures (:func:`save_figure`), histograms, images.
- ``ctx.model`` arrives in eval mode on ``ctx.device``. It is shared by every evaluator of
  the run: never change it in place. An evaluator that needs another mode or device uses
  :func:`model_state`, which restores the model afterwards.
- Randomness comes from :func:`generator` / :func:`rng`, derived from the run seed and the
  evaluator's name (:func:`seed_name`), so evaluators give the same results in any order
  (the core also reseeds the global generators before each one).
- Tables go through :func:`write_table` (CSV at full precision beside a Markdown copy).
- Figures use the house style of :mod:`robossl.figures` and go through :func:`save_figure`.
- A main loop longer than a few seconds shows a bar: :func:`track` / :func:`progress`.
- ``caption`` and ``headline`` class attributes say what the run's summary shows of it
  (:mod:`robossl.summary`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import zlib
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from robossl.context import EvalContext
from robossl.errors import ConfigError
from robossl.needs import Needs, RunParts
from robossl.progress import progress, track

if TYPE_CHECKING:
    import numpy as np
    import torch
    from matplotlib.figure import Figure

__all__ = [
    "EvalContext",
    "Evaluator",
    "Needs",
    "RunParts",
    "derived_seed",
    "seed_name",
    "generator",
    "markdown_table",
    "model_state",
    "progress",
    "rng",
    "save_figure",
    "track",
    "write_table",
]


@runtime_checkable
class Evaluator(Protocol):
    """What an entry point of group ``robossl.evaluators`` builds: called once per run."""

    def __call__(self, ctx: EvalContext) -> Mapping[str, float]:
        """Evaluate the finished run; return flat metrics (logged by the core as
        ``eval/<key>/<metric>``)."""
        ...


def derived_seed(seed: int, key: str) -> int:
    """A 63-bit seed for one evaluator from the run seed and its key (stable across runs)."""
    import numpy as np

    sequence = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, zlib.crc32(key.encode())])
    return int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def generator(ctx: EvalContext, stream: str = "") -> torch.Generator:
    """A CPU ``torch.Generator`` of this evaluator; ``stream`` names an independent one."""
    import torch

    return torch.Generator().manual_seed(derived_seed(ctx.seed, _stream_key(ctx, stream)))


def rng(ctx: EvalContext, stream: str = "") -> np.random.Generator:
    """A ``numpy.random.Generator`` of this evaluator; ``stream`` names an independent one."""
    import numpy as np

    return np.random.default_rng(derived_seed(ctx.seed, _stream_key(ctx, stream)))


def seed_name(key: str) -> str:
    """What an evaluator's random streams are seeded from: its name within its plugin
    (``accuracy`` of ``ggik.accuracy``), so the chapters' documented commands draw the numbers
    they drew before evaluators were keyed by their plugin. Evaluators of two plugins that
    share a name draw the same numbers for unrelated work, which costs nothing."""
    return key.split(".", 1)[-1]


def _stream_key(ctx: EvalContext, stream: str) -> str:
    name = seed_name(ctx.key)
    return f"{name}/{stream}" if stream else name


def write_table(
    rows: Sequence[Mapping[str, Any]],
    folder: str | Path,
    name: str,
    *,
    title: str = "",
    float_format: str = ".4g",
) -> tuple[Path, Path] | None:
    """Write ``rows`` (dicts with the same keys) as ``<name>.csv`` and ``<name>.md``.

    The CSV keeps full precision; the Markdown copy formats floats with ``float_format``
    and puts ``title`` above the table. Nothing is written for no rows (returns None).
    """
    if not rows:
        return None
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    columns = list(rows[0])
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    csv_path, md_path = folder / f"{name}.csv", folder / f"{name}.md"
    csv_path.write_text(buffer.getvalue(), encoding="utf-8")
    text = markdown_table(rows, float_format)
    md_path.write_text(f"{title}\n\n{text}" if title else text, encoding="utf-8")
    return csv_path, md_path


def markdown_table(rows: Sequence[Mapping[str, Any]], float_format: str = ".4g") -> str:
    """``rows`` as a GitHub Markdown table (the columns of the first row)."""
    columns = list(rows[0]) if rows else []

    def cell(value: Any) -> str:
        if isinstance(value, float):
            return "nan" if math.isnan(value) else format(value, float_format)
        return str(value).replace("|", "\\|")

    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    lines += ["| " + " | ".join(cell(row.get(c, "")) for c in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def save_figure(ctx: EvalContext, fig: Figure, name: str, dpi: int = 110) -> Path:
    """Save ``fig`` as ``<output_dir>/<name>.png`` and log that same image to TensorBoard.

    The PNG is rendered once with a tight bounding box and the TensorBoard image is decoded
    from it, so axis labels are never clipped in one and kept in the other. The figure is
    closed afterwards.
    """
    import matplotlib.pyplot as plt

    from robossl import figures

    figures.record(ctx.key, name, fig)
    path = Path(ctx.output_dir) / f"{name}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    path.write_bytes(buffer.getvalue())
    buffer.seek(0)
    if ctx.log is not None:  # an evaluator called outside a run has no writer: PNG only
        image = plt.imread(buffer, format="png")  # (H, W, 4) floats in [0, 1]
        ctx.log.add_image(f"eval/{ctx.key}/{name}", image[..., :3], dataformats="HWC")
    plt.close(fig)
    return path


@contextlib.contextmanager
def model_state(model: Any, *, train: bool = False, device: Any = None) -> Iterator[Any]:
    """Use ``model`` in train or eval mode (and on ``device``), then restore both.

    Example:
        ``with model_state(ctx.model, device="cpu") as model: ...`` runs on the CPU and
        hands the model back to the next evaluator as it was.
    """
    was_training = model.training
    before = _device_of(model)
    try:
        model.train(train)
        if device is not None:
            model.to(device)
        yield model
    finally:
        model.train(was_training)
        if before is not None:
            model.to(before)


def _device_of(model: Any) -> Any:
    parameter = next(iter(model.parameters()), None)
    return None if parameter is None else parameter.device


def restore_model(model: Any, device: Any) -> list[str]:
    """Put the shared model back in eval mode on ``device``; return what had changed.

    The core calls this after each evaluator, so one that forgot :func:`model_state` cannot
    change what the next one sees; the returned notes go into a warning.
    """
    changed = []
    if model.training:
        changed.append("left it in train mode")
        model.eval()
    now = _device_of(model)
    if device is not None and now is not None and now != device:
        changed.append(f"moved it to {now}")
        model.to(device)
    return changed


def check_metrics(result: Any, key: str) -> dict[str, float]:
    """The evaluator's return value as ``{name: float}``; anything else is an error."""
    if not isinstance(result, Mapping):
        raise ConfigError(
            f"Evaluator `evaluators.{key}` returned {type(result).__name__}, not a dict"
        )
    try:
        return {str(k): float(v) for k, v in result.items()}
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"Evaluator `evaluators.{key}` returned a non-numeric metric: {exc}"
        ) from exc
