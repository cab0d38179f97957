"""Checkpoint files: written atomically with a checksum, read back verified or refused.

``checkpoints/last.ckpt`` is always the latest state of the run (every epoch end, timed
saves, and the moment a SIGTERM or Ctrl-C stops it); ``checkpoints/best.ckpt`` the best epoch
by ``monitor``. Every checkpoint the project writes (these two, the SSM's rewritten ones,
GGIK's and PhotoBot's shipped weights) goes through :func:`write_checkpoint`: the file is
replaced in one step (:func:`robossl.io.atomic_write`) and its sha256 is recorded in a
sidecar ``<name>.sha256`` in ``sha256sum`` format. :func:`read_checkpoint` checks the file
against it before unpickling anything, so a file damaged on disk or in a copy is refused in
one paragraph instead of loading altered weights.

Why a sidecar and not a digest inside the checkpoint: a digest of the file's own bytes
covers every byte (zip headers, the pickle, tensor data, padding), is checked before torch
parses anything, and ``sha256sum -c`` verifies it without robossl; a digest stored inside
could only cover what torch reads back, so damage torch does not notice (padding, unused
header fields) or damage to the pickle that still parses would need a second, weaker
check. While a checkpoint is replaced, its sidecar lists the new and the old digest, so a
kill between the two renames leaves a pair that still verifies.
"""

from __future__ import annotations

import hashlib
import signal
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import timedelta
from pathlib import Path
from typing import IO, Any

from lightning.fabric.plugins import TorchCheckpointIO
from lightning.pytorch import LightningModule, Trainer
from lightning.pytorch.callbacks import Checkpoint, ModelCheckpoint
from lightning.pytorch.utilities.exceptions import SIGTERMException

from robossl.errors import ConfigError
from robossl.io import atomic_write

__all__ = [
    "BestCheckpoint",
    "ChecksummedCheckpointIO",
    "LatestCheckpoint",
    "LoadedCheckpoint",
    "checksum_path",
    "load_weights",
    "read_checkpoint",
    "read_verified",
    "use_checksummed_io",
    "write_checkpoint",
]

CHECKSUM_SUFFIX = ".sha256"
_CHUNK = 1 << 20


class BestCheckpoint(ModelCheckpoint):
    """``best.ckpt`` by the monitored metric (written by the trainer's
    :class:`ChecksummedCheckpointIO`, so atomically and with its checksum)."""

    def __init__(self, dirpath: Path, monitor: str, mode: str):
        super().__init__(
            dirpath=dirpath,
            filename="best",
            monitor=monitor,
            mode=mode,
            save_top_k=1,
            save_last=False,
            enable_version_counter=False,
        )

    def setup(self, trainer: Trainer, pl_module: LightningModule, stage: str) -> None:
        super().setup(trainer, pl_module, stage)
        use_checksummed_io(trainer)


class LatestCheckpoint(Checkpoint):
    """``last.ckpt``: the latest state, whatever the monitored metric did.

    Saved at every training-epoch end (after validation), every ``every_minutes`` of
    training when set, when training ends early (``max_time``, ``max_steps``), and when a
    SIGTERM (Slurm, ``timeout``, preemption) or Ctrl-C stops the run, so a resumed run
    continues where this one stopped. A stop during validation keeps the previous save:
    a state saved there would resume after the epoch's training batches but without their
    epoch-level metrics, leaving a gap in the curves; the resumed run redoes that epoch.
    """

    def __init__(
        self,
        dirpath: Path,
        every_minutes: float | None = None,
        resumed_at: tuple[int, int] | None = None,
    ):
        self.path = Path(dirpath) / "last.ckpt"
        self.interval = None if every_minutes is None else timedelta(minutes=every_minutes)
        self._last_save = time.monotonic()
        self._validating = False
        #: ``(epoch, global step)`` of the state in ``last.ckpt``: saved by this process, or
        #: the one this run resumed from (known without reading the file again)
        self.saved_at: tuple[int, int] | None = resumed_at
        self.interrupted_by: signal.Signals | None = None

    def setup(self, trainer: Trainer, pl_module: LightningModule, stage: str) -> None:
        use_checksummed_io(trainer)

    def _save(self, trainer: Trainer) -> None:
        trainer.save_checkpoint(self.path, weights_only=False)
        self._last_save = time.monotonic()
        self.saved_at = (trainer.current_epoch, trainer.global_step)

    def on_train_batch_end(self, trainer: Trainer, *args: Any, **kwargs: Any) -> None:
        due = self.interval and time.monotonic() - self._last_save >= self.interval.total_seconds()
        if due:
            self._save(trainer)

    def on_validation_start(self, trainer: Trainer, pl_module: LightningModule) -> None:
        self._validating = True

    def on_validation_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        self._validating = False

    def on_train_epoch_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        if not trainer.sanity_checking:
            self._save(trainer)

    def on_train_end(self, trainer: Trainer, pl_module: LightningModule) -> None:
        if trainer.global_step and (self.saved_at or (0, -1))[1] != trainer.global_step:
            self._save(trainer)

    def on_exception(self, trainer: Trainer, pl_module: LightningModule, exc: BaseException):
        if not isinstance(exc, SIGTERMException | KeyboardInterrupt):
            return
        self.interrupted_by = signal.SIGTERM if isinstance(exc, SIGTERMException) else signal.SIGINT
        if trainer.global_step and not self._validating:
            self._save(trainer)

    def saved_state(self) -> tuple[int, int] | None:
        """``(epoch, global step)`` held by ``last.ckpt`` now, or None when this run has none."""
        return self.saved_at


@dataclass
class LoadedCheckpoint:
    """A checkpoint read and verified once, handed whole to the one part that uses it.

    The run reads its checkpoint before anything is built (so a bad file fails first) and
    passes this on: to :func:`load_weights`, or to Lightning for a resume. :meth:`take`
    gives the contents away and forgets them, so the run never holds a second copy of the
    weights beside the model's.

    Attributes:
        path: the file it was read from.
        epoch: the checkpoint's epoch (0 when it records none).
        global_step: its optimizer step count (0 when it records none).
        logger_step: the step the TensorBoard logger writes next after a resume from it.
    """

    path: Path
    epoch: int
    global_step: int
    logger_step: int
    _contents: dict[str, Any] | None = field(default=None, repr=False)

    @classmethod
    def read(cls, path: str | Path) -> LoadedCheckpoint:
        """Read and verify ``path`` (see :func:`read_checkpoint`)."""
        contents = read_checkpoint(path)
        loops = contents.get("loops", {}).get("fit_loop", {}).get("epoch_loop.state_dict", {})
        step = int(contents.get("global_step", 0))
        return cls(
            path=Path(path),
            epoch=int(contents.get("epoch", 0)),
            global_step=step,
            logger_step=int(loops.get("_batches_that_stepped", step)),
            _contents=contents,
        )

    def take(self) -> dict[str, Any]:
        """The contents, once; a second call is a bug of the caller."""
        if self._contents is None:
            raise RuntimeError(f"the contents of {self.path} were already handed over")
        contents, self._contents = self._contents, None
        return contents


class ChecksummedCheckpointIO(TorchCheckpointIO):
    """Lightning's checkpoint I/O through :func:`write_checkpoint` and :func:`read_checkpoint`.

    Installed in every Trainer of a run, so whatever Lightning saves (``best.ckpt``,
    ``last.ckpt``) carries its checksum and whatever it resumes from is verified. A resume
    passes the :class:`LoadedCheckpoint` the run already read, which is handed to Lightning
    instead of reading the file a second time.
    """

    def __init__(self, resume: LoadedCheckpoint | None = None):
        self._resume = resume

    def save_checkpoint(
        self, checkpoint: dict[str, Any], path: Any, storage_options: Any | None = None
    ) -> None:
        """Write ``checkpoint`` atomically with its sidecar checksum."""
        if storage_options is not None:
            raise TypeError(f"{type(self).__name__} takes no storage_options")
        write_checkpoint(checkpoint, path)

    def load_checkpoint(self, path: Any, map_location: Any = None, weights_only: Any = None):
        """The verified contents of ``path`` (the pre-read ones when it is the resumed file)."""
        resume, self._resume = self._resume, None
        if resume is not None and resume.path == Path(path):
            return resume.take()
        return read_verified(path)

    def remove_checkpoint(self, path: Any) -> None:
        """Delete a checkpoint and its checksum file."""
        super().remove_checkpoint(path)
        checksum_path(path).unlink(missing_ok=True)


def use_checksummed_io(trainer: Trainer) -> None:
    """Make ``trainer`` save through :class:`ChecksummedCheckpointIO` (the core's callbacks
    call this, so a Trainer built without :func:`robossl.training.make_trainer` still
    writes checkpoints with their checksums); one it already has is kept."""
    if not isinstance(trainer.strategy.checkpoint_io, ChecksummedCheckpointIO):
        trainer.strategy.checkpoint_io = ChecksummedCheckpointIO()


def checksum_path(path: str | Path) -> Path:
    """The sidecar checksum file of checkpoint ``path``: ``<path>.sha256``."""
    path = Path(path)
    return path.with_name(path.name + CHECKSUM_SUFFIX)


def write_checkpoint(checkpoint: Mapping[str, Any], path: str | Path) -> Path:
    """``torch.save`` ``checkpoint`` to ``path`` atomically and record its sha256 beside it.

    The digest is taken of the bytes as they are written (no second read). Until the new
    file is in place the sidecar lists both digests, so the pair verifies after a kill at
    any moment; then it lists the new one only.
    """
    import torch

    path = Path(path)
    sidecar = checksum_path(path)
    kept = _recorded_digests(sidecar) if path.is_file() and sidecar.is_file() else []
    digest = hashlib.sha256()

    def save(handle: IO[bytes]) -> None:
        torch.save(checkpoint, _HashingWriter(handle, digest))
        atomic_write(sidecar, _sidecar_text(path, [digest.hexdigest(), *kept]))

    atomic_write(path, save)
    atomic_write(sidecar, _sidecar_text(path, [digest.hexdigest()]))
    return path


class _HashingWriter:
    """A binary file that feeds what is written through a digest (what ``torch.save`` needs)."""

    def __init__(self, handle: IO[bytes], digest: Any):
        self._handle, self._digest = handle, digest

    def write(self, data: bytes) -> int:
        self._digest.update(data)
        return self._handle.write(data)

    def flush(self) -> None:
        self._handle.flush()


def _sidecar_text(path: Path, digests: list[str]) -> str:
    return "".join(f"{d}  {path.name}\n" for d in dict.fromkeys(digests))


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """A checkpoint's contents (tensors only: ``weights_only``), verified against its sidecar.

    The file is hashed and loaded through one open handle, so what was checked is what is
    loaded, and it is read from the disk once.

    Raises:
        ConfigError: the file is missing, has no (or an unreadable) checksum file, does not
            match its checksum, or is not a checkpoint; one paragraph saying what to do.
    """
    checkpoint = read_verified(path)
    if not isinstance(checkpoint, dict) or "state_dict" not in checkpoint:
        raise ConfigError(_unreadable(Path(path), ValueError("it holds no 'state_dict'")))
    return checkpoint


def read_verified(path: str | Path) -> Any:
    """Whatever ``torch.save`` wrote to ``path`` (tensors only), verified against its sidecar.

    :func:`read_checkpoint` for files that are not whole checkpoints: the bare state dict
    Lightning's spawn strategies pass from the training processes back to the main one.

    Raises:
        ConfigError: as :func:`read_checkpoint`, but any contents are accepted.
    """
    import torch

    path = Path(path)
    expected = _expected_digests(path)
    try:
        with path.open("rb") as handle:
            actual = _sha256(handle)
            if actual not in expected:
                raise ConfigError(_damaged(path, actual, expected))
            handle.seek(0)
            with warnings.catch_warnings():  # a foreign file's "pickle protocol" is noise here
                warnings.filterwarnings("ignore", message="Detected pickle protocol")
                checkpoint = torch.load(handle, map_location="cpu", weights_only=True)
    except ConfigError:
        raise
    except Exception as exc:  # whatever the unpickler meets in a foreign file is one error
        raise ConfigError(_unreadable(path, exc)) from exc
    return checkpoint


def _expected_digests(path: Path) -> list[str]:
    """The digests the sidecar of ``path`` accepts; a ConfigError when there are none."""
    sidecar = checksum_path(path)
    if not path.is_file():
        raise ConfigError(
            f"Checkpoint {path} does not exist (or is not a file). Give the path of a .ckpt file."
        )
    if not sidecar.is_file():
        raise ConfigError(
            f"Checkpoint {path} has no checksum file {sidecar.name} beside it, so robossl cannot "
            f"tell whether it is intact. Every checkpoint robossl writes has one: copy it along "
            f"with the checkpoint. For a checkpoint from elsewhere that you trust, record its "
            f"checksum first: `sha256sum {path} > {sidecar}`."
        )
    digests = _recorded_digests(sidecar)
    if not digests:
        raise ConfigError(
            f"Checksum file {sidecar} of checkpoint {path} holds no sha256 digest (it should "
            f"read `<64 hex digits>  {path.name}`); it is damaged. Use an intact copy of both "
            f"files, or, if you trust the checkpoint, rewrite it: `sha256sum {path} > {sidecar}`."
        )
    return digests


def _recorded_digests(sidecar: Path) -> list[str]:
    """The sha256 digests listed in a ``sha256sum``-format file (none when it is unreadable)."""
    try:
        lines = sidecar.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    words = [line.split()[0].lower() for line in lines if line.split()]
    return [w for w in words if len(w) == 64 and all(c in "0123456789abcdef" for c in w)]


def _sha256(handle: IO[bytes]) -> str:
    digest = hashlib.sha256()
    for chunk in iter(lambda: handle.read(_CHUNK), b""):
        digest.update(chunk)
    return digest.hexdigest()


def _damaged(path: Path, actual: str, expected: list[str]) -> str:
    return (
        f"Checkpoint {path} is damaged: its sha256 is {actual[:16]}..., but "
        f"{checksum_path(path).name} records {expected[0][:16]}...; the file changed after "
        f"robossl wrote it (a disk or copy error, or an edit), so its weights cannot be "
        f"trusted and it was not loaded. Use an intact copy (for a resume, "
        f"`checkpoints/best.ckpt` of the same run may be intact) or train again."
    )


def load_weights(model: Any, source: str | Path | LoadedCheckpoint) -> dict[str, Any]:
    """Load a checkpoint's weights into ``model``: a path, or a :class:`LoadedCheckpoint`
    (whose contents are taken, so no copy outlives the call).

    Returns:
        The contents loaded; a caller that rewrites the file keeps them, the others drop
        them at once.

    Raises:
        ConfigError: the file is not an intact checkpoint, or not one of this model.
    """
    loaded = source if isinstance(source, LoadedCheckpoint) else LoadedCheckpoint.read(source)
    checkpoint = loaded.take()
    try:
        model.on_load_checkpoint(checkpoint)
        model.load_state_dict(checkpoint["state_dict"])
    except (RuntimeError, KeyError, ValueError) as exc:
        raise ConfigError(
            f"Checkpoint {loaded.path} does not fit {type(model).__name__}: "
            f"{type(exc).__name__}: {_state_dict_mismatch(exc)}. Is it a checkpoint of this "
            f"model with these sizes and options (compare the run's .hydra/config.yaml with "
            f"this one's)?"
        ) from exc
    return checkpoint


def _state_dict_mismatch(exc: BaseException, limit: int = 400) -> str:
    """torch's multi-line ``load_state_dict`` report on one line, cut to ``limit`` characters.

    Its first line names only the model; the missing, unexpected or mis-shaped keys that
    follow are what tell a user which option differs from the one the checkpoint had.
    """
    text = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _unreadable(path: str | Path, exc: BaseException) -> str:
    import pickle

    if isinstance(exc, pickle.UnpicklingError):
        reason = "its contents are not a saved checkpoint"
    elif isinstance(exc, EOFError):
        reason = "it ends early (truncated)"
    else:
        text = str(exc).strip()
        first = text.splitlines()[0][:200] if text else ""
        reason = f"{type(exc).__name__}: {first}" if first else type(exc).__name__
    return (
        f"Checkpoint {path} could not be read: {reason}. It matches its checksum, so it is "
        f"the file that was recorded, but it is not a checkpoint written by torch.save (a "
        f"Lightning .ckpt). Give a .ckpt file written by a robossl run."
    )
