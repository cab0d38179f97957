"""Files and folders written whole or not at all: the project's one atomic write.

A file the project writes (results, checkpoints, shipped weights) must never be seen
half-written, whether the process is killed while writing or the machine loses power just
after. :func:`atomic_write` writes into a temporary file in the target's own folder (so the
rename never crosses file systems), flushes it to the disk, renames it over the target in
one step and makes that rename durable; a failure at any point leaves the previous file
untouched and no temporary file behind. :func:`atomic_folder` does the same for a folder
filled file by file (a rendered gallery).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

__all__ = ["atomic_folder", "atomic_write"]

Content = bytes | str | Callable[[BinaryIO], object]


def atomic_write(path: str | os.PathLike[str], content: Content) -> Path:
    """Replace ``path`` with ``content`` in one step; returns the path.

    Args:
        path: the file to write; its folder is created when missing.
        content: bytes, text (written as UTF-8), or a callback that writes into the binary
            file object it is given (``lambda f: torch.save(state, f)``).

    Raises:
        OSError: the folder cannot be written; the previous file is kept as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            _write(handle, content)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _sync_folder(path.parent)
    return path


@contextmanager
def atomic_folder(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield an empty temporary sibling of ``path`` to fill; it becomes ``path`` on success.

    ``path`` must be absent or an empty folder (the rename replaces only those). If the
    body raises, the temporary folder and everything in it are deleted and ``path`` is
    left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        yield work
        os.replace(work, path)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    _sync_folder(path.parent)


def _write(handle: BinaryIO, content: Content) -> None:
    if isinstance(content, str):
        handle.write(content.encode("utf-8"))
    elif isinstance(content, bytes | bytearray | memoryview):
        handle.write(content)
    else:
        content(handle)


def _sync_folder(folder: Path) -> None:
    """Make the rename itself durable (POSIX); a no-op where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
