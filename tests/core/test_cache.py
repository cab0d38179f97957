"""The dataset cache: built once across processes, verified, regenerated, never half-written."""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import signal
from functools import partial
from pathlib import Path

import pytest

from robossl.cache import MANIFEST, cache_key, get_or_build
from robossl.errors import ConfigError

CONFIG = {"robot": "panda", "num_problems": 64, "joint_limits": [-2.9, 2.9], "seed": 3}


def write_data(folder: Path, *, counter: Path, size: int = 4096) -> None:
    """A real little build: a data file and a nested one, and a line in ``counter``."""
    with counter.open("a") as f:
        f.write(f"{os.getpid()}\n")
    (folder / "problems.bin").write_bytes(bytes(range(256)) * (size // 256))
    (folder / "meta").mkdir()
    (folder / "meta" / "info.json").write_text(json.dumps({"n": size}))


def read_entry(entry: Path) -> dict[str, bytes]:
    return {
        p.relative_to(entry).as_posix(): p.read_bytes() for p in entry.rglob("*") if p.is_file()
    }


def builds(counter: Path) -> int:
    return len(counter.read_text().splitlines()) if counter.exists() else 0


def leftovers(cache_dir: Path) -> list[str]:
    return sorted(p.name for p in cache_dir.iterdir() if p.name.startswith("."))


# --- two processes at once --------------------------------------------------------------------


class _SetOnWait(logging.Handler):
    """Sets an event when this process logs that it waits for another one's build."""

    def __init__(self, event):
        super().__init__()
        self.event = event
        self.waited = False

    def emit(self, record: logging.LogRecord) -> None:
        if "waiting for another process" in record.getMessage():
            self.waited = True
            self.event.set()


def _build_after_other_waits(folder: Path, *, counter: Path, other_waits) -> None:
    # Hold the build open until the other process is blocked on the lock, so the
    # test really exercises two processes asking for one entry at the same time.
    assert other_waits.wait(timeout=60), "the second process never waited for the lock"
    write_data(folder, counter=counter)


def _worker(cache_dir, counter, barrier, other_waits, results) -> None:
    handler = _SetOnWait(other_waits)
    logger = logging.getLogger("robossl.cache")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    build = partial(_build_after_other_waits, counter=counter, other_waits=other_waits)
    barrier.wait(timeout=60)
    entry = get_or_build(cache_dir, "ik-problems", CONFIG, "1", build)
    results.put((os.getpid(), str(entry), read_entry(entry), handler.waited))


def test_two_processes_build_once_and_both_read_it(tmp_path: Path) -> None:
    ctx = multiprocessing.get_context("spawn")
    cache_dir, counter = tmp_path / "cache", tmp_path / "builds.txt"
    barrier, other_waits, results = ctx.Barrier(2), ctx.Event(), ctx.Queue()
    procs = [
        ctx.Process(target=_worker, args=(cache_dir, counter, barrier, other_waits, results))
        for _ in range(2)
    ]
    for p in procs:
        p.start()
    got = [results.get(timeout=120) for _ in procs]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    assert builds(counter) == 1
    (_, entry_a, data_a, waited_a), (_, entry_b, data_b, waited_b) = got
    assert entry_a == entry_b
    assert data_a == data_b
    assert data_a["problems.bin"] == bytes(range(256)) * 16
    assert sorted([waited_a, waited_b]) == [False, True]  # exactly one waited on the other
    assert leftovers(cache_dir) == []


# --- one process ------------------------------------------------------------------------------


def test_built_once_then_read_with_a_manifest(tmp_path: Path) -> None:
    counter = tmp_path / "builds.txt"
    build = partial(write_data, counter=counter)
    first = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    second = get_or_build(
        tmp_path / "cache", "ik-problems", dict(reversed(CONFIG.items())), "1", build
    )
    assert first == second
    assert builds(counter) == 1
    assert first.name == f"ik-problems-{cache_key(CONFIG, '1')[:16]}"
    manifest = json.loads((first / MANIFEST).read_text())
    assert manifest["config"] == CONFIG
    assert manifest["version"] == "1"
    assert manifest["files"]["problems.bin"]["size"] == 4096
    assert set(manifest["files"]) == {"problems.bin", "meta/info.json"}


def test_key_changes_with_version_and_config_not_key_order() -> None:
    assert cache_key(CONFIG, "1") != cache_key(CONFIG, "2")
    assert cache_key(CONFIG, "1") != cache_key({**CONFIG, "seed": 4}, "1")
    assert cache_key(CONFIG, "1") == cache_key(dict(sorted(CONFIG.items())), "1")


def test_new_version_gets_its_own_entry(tmp_path: Path) -> None:
    counter = tmp_path / "builds.txt"
    build = partial(write_data, counter=counter)
    old = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    new = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "2", build)
    assert old != new and old.is_dir() and new.is_dir()
    assert builds(counter) == 2


def test_omegaconf_config_shares_the_entry_of_the_plain_dict(tmp_path: Path) -> None:
    from omegaconf import OmegaConf

    node = OmegaConf.create({"dataset": {**CONFIG, "n": "${dataset.num_problems}"}})
    assert cache_key(node.dataset, "1") == cache_key({**CONFIG, "n": 64}, "1")


def test_truncated_file_is_regenerated(tmp_path: Path) -> None:
    counter = tmp_path / "builds.txt"
    build = partial(write_data, counter=counter)
    entry = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    (entry / "problems.bin").write_bytes(b"half")
    again = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    assert again == entry
    assert builds(counter) == 2
    assert (entry / "problems.bin").read_bytes() == bytes(range(256)) * 16
    assert leftovers(tmp_path / "cache") == []


@pytest.mark.parametrize("offset", [0, 100, 4096 - 1024])
def test_same_size_damage_is_caught_by_content(tmp_path: Path, offset: int) -> None:
    counter = tmp_path / "builds.txt"
    build = partial(write_data, counter=counter)
    entry = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    with (entry / "problems.bin").open("r+b") as f:  # zeros over the data, size unchanged
        f.seek(offset)
        f.write(bytes(1024))
    assert (entry / "problems.bin").stat().st_size == 4096
    again = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    assert again == entry
    assert builds(counter) == 2
    assert (entry / "problems.bin").read_bytes() == bytes(range(256)) * 16
    assert leftovers(tmp_path / "cache") == []


@pytest.mark.parametrize("damage", ["delete_file", "add_file", "delete_manifest", "bad_manifest"])
def test_incomplete_or_altered_entry_is_regenerated(tmp_path: Path, damage: str) -> None:
    counter = tmp_path / "builds.txt"
    build = partial(write_data, counter=counter)
    entry = get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    if damage == "delete_file":
        (entry / "meta" / "info.json").unlink()
    elif damage == "add_file":
        (entry / "stray.txt").write_text("written after the build")
    elif damage == "delete_manifest":
        (entry / MANIFEST).unlink()
    else:
        (entry / MANIFEST).write_text('{"files": ')
    get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    assert builds(counter) == 2
    assert set(read_entry(entry)) == {"problems.bin", "meta/info.json", MANIFEST}


class BuildFailed(RuntimeError):
    pass


def _half_then_raise(folder: Path) -> None:
    (folder / "problems.bin").write_bytes(b"partial")
    raise BuildFailed("simulator crashed")


def test_raising_build_leaves_nothing_and_reraises(tmp_path: Path) -> None:
    cache_dir = tmp_path / "cache"
    with pytest.raises(BuildFailed, match="simulator crashed"):
        get_or_build(cache_dir, "ik-problems", CONFIG, "1", _half_then_raise)
    assert [p.name for p in cache_dir.iterdir() if not p.name.endswith(".lock")] == []
    counter = tmp_path / "builds.txt"
    entry = get_or_build(
        cache_dir, "ik-problems", CONFIG, "1", partial(write_data, counter=counter)
    )
    assert builds(counter) == 1 and (entry / MANIFEST).is_file()


def _killed_mid_build(cache_dir: Path) -> None:
    def build(folder: Path) -> None:
        (folder / "problems.bin").write_bytes(b"partial")
        os.kill(os.getpid(), signal.SIGKILL)

    get_or_build(cache_dir, "ik-problems", CONFIG, "1", build)


def test_temp_folder_of_a_killed_build_is_cleaned_up(tmp_path: Path) -> None:
    cache_dir = tmp_path / "cache"
    proc = multiprocessing.get_context("spawn").Process(target=_killed_mid_build, args=(cache_dir,))
    proc.start()
    proc.join(timeout=120)
    assert proc.exitcode == -signal.SIGKILL
    assert len([p for p in leftovers(cache_dir) if ".tmp-" in p]) == 1  # what the kill left
    counter = tmp_path / "builds.txt"
    entry = get_or_build(
        cache_dir, "ik-problems", CONFIG, "1", partial(write_data, counter=counter)
    )
    assert builds(counter) == 1
    assert (entry / "problems.bin").stat().st_size == 4096
    assert leftovers(cache_dir) == []


def test_build_must_not_write_the_manifest(tmp_path: Path) -> None:
    def build(folder: Path) -> None:
        (folder / MANIFEST).write_text("{}")

    with pytest.raises(ValueError, match="reserved name"):
        get_or_build(tmp_path / "cache", "ik-problems", CONFIG, "1", build)
    assert [p.name for p in (tmp_path / "cache").iterdir() if not p.name.endswith(".lock")] == []


@pytest.mark.parametrize("name", ["../escape", "a/b", "a\\b", "", ".hidden", "..", None])
def test_bad_name_is_a_config_error(tmp_path: Path, name) -> None:
    with pytest.raises(ConfigError, match="entry name"):
        get_or_build(tmp_path / "cache", name, CONFIG, "1", lambda folder: None)
    assert not (tmp_path / "cache").exists()


@pytest.mark.parametrize(
    ("config", "where"),
    [
        ({"root": Path("/tmp")}, "config.root"),
        ({"sizes": [1, {2, 3}]}, r"config.sizes\[1\]"),
        ({"noise": float("nan")}, "config.noise"),
        ({"table": {1: "a"}}, "key 1 under config.table"),
    ],
)
def test_non_json_config_is_a_config_error(tmp_path: Path, config, where: str) -> None:
    with pytest.raises(ConfigError, match=where):
        get_or_build(tmp_path / "cache", "ik-problems", config, "1", lambda folder: None)


def test_bad_version_and_cache_dir_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="version"):
        get_or_build(tmp_path / "cache", "ik-problems", CONFIG, 1, lambda folder: None)
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(ConfigError, match="cache_dir"):
        get_or_build(tmp_path / "file", "ik-problems", CONFIG, "1", lambda folder: None)
