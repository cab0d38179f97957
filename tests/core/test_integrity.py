"""Files are never used damaged: checksummed checkpoints, damaged and foreign files.

The checkpoints here come from real Lightning runs of the scaffolded ``coretest`` plugin;
the CLI checks start the real ``robossl`` command.
"""

from __future__ import annotations

import hashlib
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from cli_runner import robossl

from robossl.checkpoints import checksum_path, read_checkpoint, write_checkpoint
from robossl.errors import ConfigError

TINY = ["experiment=coretest/quick", "trainer.max_epochs=1", "dataset.num_samples=200"]

#: Opens of files for reading, recorded while ``_OPENED`` holds a list (see ``opened``).
_OPENED: list[list[str]] = []


def _record_opens(event: str, args: tuple) -> None:
    if event == "open" and _OPENED and isinstance(args[0], str | Path):
        mode = args[1] if len(args) > 1 and isinstance(args[1], str) else "r"
        if "r" in mode and "+" not in mode:
            _OPENED[-1].append(str(Path(args[0])))


sys.addaudithook(_record_opens)


def reads_of(path: Path, action) -> int:
    """How many times ``action()`` opens ``path`` for reading (Python's audit events)."""
    _OPENED.append([])
    try:
        action()
    finally:
        seen = _OPENED.pop()
    return seen.count(str(path))


@pytest.fixture
def checkpoint(run_in_process) -> Path:
    """``last.ckpt`` of a real one-epoch Lightning run."""
    return run_in_process(*TINY) / "checkpoints" / "last.ckpt"


def damaged_copy(source: Path, target: Path, offset: int, rng: random.Random) -> None:
    """``source`` with 64 bytes from ``offset`` replaced by different ones; sidecar copied."""
    data = bytearray(source.read_bytes())
    for i in range(offset, offset + 64):
        data[i] ^= rng.randrange(1, 256)  # never 0: every one of the 64 bytes changes
    target.write_bytes(bytes(data))
    if target != source:
        shutil.copyfile(checksum_path(source), checksum_path(target))


def test_a_checkpoint_damaged_anywhere_is_refused_never_loaded(checkpoint, tmp_path):
    size = checkpoint.stat().st_size
    offsets = [round(i * (size - 64) / 59) for i in range(60)]  # header to central directory
    rng = random.Random(18)
    damaged = tmp_path / "damaged.ckpt"
    for offset in offsets:
        damaged_copy(checkpoint, damaged, offset, rng)
        with pytest.raises(ConfigError) as info:
            read_checkpoint(damaged)
        message = str(info.value)
        assert "is damaged" in message and str(damaged) in message, offset
        assert "\n" not in message and "intact copy" in message
    assert read_checkpoint(checkpoint)["state_dict"]  # the original still loads


def test_the_sidecar_is_sha256sum_format_and_guards_itself(checkpoint, tmp_path):
    folder = checkpoint.parent
    check = subprocess.run(
        ["sha256sum", "-c", checksum_path(checkpoint).name], cwd=folder, capture_output=True
    )
    assert check.returncode == 0, check.stdout + check.stderr
    copy = tmp_path / "copy.ckpt"
    shutil.copyfile(checkpoint, copy)
    with pytest.raises(ConfigError, match=r"no checksum file copy\.ckpt\.sha256.*sha256sum"):
        read_checkpoint(copy)
    digest = hashlib.sha256(checkpoint.read_bytes()).hexdigest()
    wrong = ("0" if digest[0] != "0" else "1") + digest[1:]
    checksum_path(copy).write_text(f"{wrong}  copy.ckpt\n")
    with pytest.raises(ConfigError, match="is damaged"):
        read_checkpoint(copy)
    checksum_path(copy).write_text("not a digest\n")
    with pytest.raises(ConfigError, match="holds no sha256 digest"):
        read_checkpoint(copy)


def test_rewriting_a_checkpoint_leaves_one_digest_of_the_new_file(checkpoint):
    state = read_checkpoint(checkpoint)
    state["epoch"] = 7
    write_checkpoint(state, checkpoint)
    (line,) = checksum_path(checkpoint).read_text().splitlines()
    assert line == f"{hashlib.sha256(checkpoint.read_bytes()).hexdigest()}  last.ckpt"
    assert read_checkpoint(checkpoint)["epoch"] == 7
    assert not [p.name for p in checkpoint.parent.iterdir() if p.name.endswith(".tmp")]


def first_byte_files(folder: Path) -> list[Path]:
    """Non-checkpoint files, each with its checksum recorded (trusted, but foreign)."""
    rng = random.Random(101)
    heads = [b"", b"PK\x03\x04", b"\x80\x02", b"e", b"]", b"}q\x00", b"\x00", b"\xff", b"{"]
    heads += [bytes([b]) for b in rng.sample(range(256), 24)]
    files = []
    for i, head in enumerate(heads):
        path = folder / f"foreign{i}.bin"
        body = rng.randbytes(rng.randrange(0, 3000)) if head else b""
        path.write_bytes(head + body)
        checksum_path(path).write_text(f"{hashlib.sha256(path.read_bytes()).hexdigest()}  x\n")
        files.append(path)
    return files


def test_foreign_files_are_one_error_whatever_their_first_byte(tmp_path):
    for path in first_byte_files(tmp_path):
        with pytest.raises(ConfigError, match="could not be read") as info:
            read_checkpoint(path)
        assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_every_first_byte_is_one_error(tmp_path):
    rng = random.Random(7)
    for first in range(256):
        path = tmp_path / "file.bin"
        path.write_bytes(bytes([first]) + rng.randbytes(200))
        checksum_path(path).write_text(f"{hashlib.sha256(path.read_bytes()).hexdigest()}  x\n")
        with pytest.raises(ConfigError, match="could not be read"):
            read_checkpoint(path)


def test_evaluating_a_checkpoint_reads_it_once(run_in_process, checkpoint):
    assert reads_of(checkpoint, lambda: run_in_process(*TINY, f"ckpt={checkpoint}")) == 1


def test_resuming_reads_last_ckpt_once(run_in_process, checkpoint):
    resumed = checkpoint.parents[2] / "run1"  # the run dir of run_in_process's next call
    shutil.copytree(checkpoint.parent, resumed / "checkpoints")
    last = resumed / "checkpoints" / "last.ckpt"
    again = [*TINY[:1], "trainer.max_epochs=2", *TINY[2:], "ckpt=last"]
    assert reads_of(last, lambda: run_in_process(*again)) == 1
    assert read_checkpoint(last)["epoch"] == 1  # it trained on, from the checkpoint


# --- through the real CLI -----------------------------------------------------------------


def one_paragraph_error(result: subprocess.CompletedProcess, *needles: str) -> str:
    """The CLI failed with one message (no traceback) holding every needle."""
    assert result.returncode != 0, result.stdout[-2000:]
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    (line,) = [line for line in result.stderr.splitlines() if "robossl" in line]
    for needle in needles:
        assert needle in line, line
    return line


@pytest.mark.slow
def test_damaged_checkpoints_are_refused_by_the_cli(checkpoint, plugin_site, tmp_path):
    damaged = tmp_path / "damaged.ckpt"
    damaged_copy(checkpoint, damaged, checkpoint.stat().st_size // 2, random.Random(0))
    for key in ("ckpt", "init_weights"):
        result = robossl([*TINY, f"{key}={damaged}"], tmp_path, plugin_site)
        one_paragraph_error(result, str(damaged), "is damaged")
    damaged_copy(checkpoint, checkpoint, 4096, random.Random(1))
    resume = [*TINY, "ckpt=last", f"hydra.run.dir={checkpoint.parents[1]}"]
    one_paragraph_error(robossl(resume, tmp_path, plugin_site), str(checkpoint), "is damaged")


@pytest.mark.slow
def test_non_checkpoint_files_are_one_paragraph_from_the_cli(plugin_site, tmp_path):
    # every first byte is one error in read_checkpoint (the tests above); here the CLI shows
    # it as one paragraph for both keys: a zip that is no checkpoint, and a pickle opcode
    # (the `KeyError: 101` of issue 18)
    _, zipped, _, opcode, *_ = first_byte_files(tmp_path)
    untrusted = tmp_path / "untrusted.bin"
    untrusted.write_bytes(b"e" + bytes(100))
    for key, path in [("ckpt", zipped), ("init_weights", opcode)]:
        result = robossl([*TINY, f"{key}={path}"], tmp_path, plugin_site)
        one_paragraph_error(result, str(path), "could not be read")
    result = robossl([*TINY, f"init_weights={untrusted}"], tmp_path, plugin_site)
    one_paragraph_error(result, str(untrusted), "no checksum file")
