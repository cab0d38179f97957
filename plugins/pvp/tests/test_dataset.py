"""pvp.demos: collection that survives SIGKILL, continues on rerun, caches and serves windows."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec
from robossl_pvp.collection import CollectionConfig
from robossl_pvp.dataset import PvPDemos
from robossl_pvp.demos import DemoFile
from robossl_pvp.evaluators.placing import pick_config
from robossl_pvp.tasks import make_dish_rack

SIMULATOR = SimulatorSpec.of(make_dish_rack, num_plates=1, image_size=32, random_state=0)

COLLECT = """
import sys
from robossl.sim import SimulatorSpec
from robossl_pvp.dataset import PvPDemos
from robossl_pvp.tasks import make_dish_rack
simulator = SimulatorSpec.of(make_dish_rack, num_plates=1, image_size=32, random_state=0)
PvPDemos(simulator, sys.argv[1], num_demos=3, num_workers=0, batch_size=4).prepare_data()
"""


def committed(path) -> int:
    try:
        return DemoFile(path).num_demos
    except ConfigError:  # not there yet, empty, or open for writing this instant
        return 0


def test_sigkill_keeps_committed_episodes_and_a_rerun_continues(tmp_path):
    cache = tmp_path / "cache"
    # Three demos: after the first commit two more episodes run, seconds in which to kill it.
    data = PvPDemos(SIMULATOR, str(cache), num_demos=3, num_workers=0, batch_size=4)
    work = data.work_file
    proc = subprocess.Popen([sys.executable, "-c", COLLECT, str(cache)])
    deadline = time.monotonic() + 600  # a hang guard: the event is the first commit
    while committed(work) < 1:
        assert proc.poll() is None, "collection ended before its first commit"
        assert time.monotonic() < deadline, "collection did not commit in 600 s"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed = DemoFile(work, {"wrist_rgb": (32, 32, 3)}, action_dim=7)
    assert 1 <= killed.num_demos < 3
    first = killed.episode(0)

    data.prepare_data()  # continues the work file, then moves it into the cache entry
    assert not work.exists()
    stats = data.collection_stats()
    assert stats["demos"] == 3
    assert stats["episodes"] == 3 + sum(stats["failures"].values())
    np.testing.assert_array_equal(data.demo_file.episode(0).actions, first.actions)
    assert data.demo_file.mask("valid") == [0] and data.demo_file.mask("train") == [1, 2]

    batch = next(iter(data.train_dataloader()))
    assert batch["frames"].shape[1:] == (12, 32, 32)
    assert float(batch["frames"].min()) >= 0.0 and float(batch["frames"].max()) <= 1.0
    assert batch["action"].shape[1:] == (7,)
    low, high = data.action_stats()
    assert low.shape == high.shape == (7,) and (low <= high).all()
    # the first step sees its frame four times (the policy's padding)
    windows = data.val_dataloader().dataset
    frames = windows[0]["frames"]
    for k in range(1, 4):
        np.testing.assert_array_equal(frames[3 * k : 3 * k + 3], frames[:3])

    stored = data.demo_file.path.stat().st_mtime_ns
    again = PvPDemos(SIMULATOR, str(cache), num_demos=3, num_workers=0, batch_size=4)
    again.setup()  # read from the cache, not collected again: no work file, same file
    assert not again.work_file.exists()
    assert again.demo_file.path.stat().st_mtime_ns == stored
    assert again.collection_stats() == stats


def test_bad_arguments_are_one_error():
    with pytest.raises(ConfigError, match="needs a simulator"):
        PvPDemos(None)


@pytest.mark.slow
def test_unknown_target_names_the_scene(tmp_path):
    data = PvPDemos(SIMULATOR, str(tmp_path), num_demos=1, target="red cup", num_workers=0)
    with pytest.raises(ConfigError, match="no object in the scene answers to 'red cup'"):
        data.prepare_data()


def _descendants(pid: int) -> list[int]:
    """Every live process below ``pid`` (read from /proc; zombies left out)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, IndexError):
            continue
        if fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [pid]
    while todo:
        below = children.get(todo.pop(), [])
        found += below
        todo += below
    return found


def _pool_workers(pid: int) -> list[int]:
    """The spawned pool workers below ``pid`` (not multiprocessing's resource tracker)."""
    workers = []
    for child in _descendants(pid):
        try:
            command = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ")
        except FileNotFoundError:
            continue
        if b"spawn_main" in command and b"resource_tracker" not in command:
            workers.append(child)
    return workers


def _alive(pids: list[int]) -> list[int]:
    alive = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except FileNotFoundError:
            continue
        if state != "Z":
            alive.append(pid)
    return alive


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_collection_leaves_no_worker_behind(tmp_path, sig):
    """The real CLI collecting with two workers, killed: its workers end with it."""
    env = {**os.environ, "ROBOSSL_CACHE": str(tmp_path / "cache"), "MUJOCO_GL": "egl"}
    command = [sys.executable, "-m", "robossl.cli", "experiment=pvp/quick", "dataset.num_workers=2"]
    command.append(f"hydra.run.dir={tmp_path / 'run'}")
    proc = subprocess.Popen(command, env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not (workers := _pool_workers(proc.pid)):
        assert proc.poll() is None, proc.stderr.read()[-2000:]
        assert time.monotonic() < deadline, "collection never started its workers"
        time.sleep(0.1)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    deadline = time.monotonic() + 30
    while _alive(workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(workers), f"workers {_alive(workers)} outlived the CLI ({sig.name})"
    if sig == signal.SIGTERM:
        assert proc.returncode == 128 + signal.SIGTERM
        assert "stopped by SIGTERM" in err and "Run the same command again" in err
        assert "Traceback" not in err and "leaked semaphore" not in err


def test_placing_starts_are_picked_as_the_runs_demonstrations_were(tmp_path):
    data = PvPDemos(
        SIMULATOR, str(tmp_path), noise=True, ccg=False, planner="point_cloud", retrieval_speed=0.3
    )
    picks = pick_config(data, "blue plate")
    assert picks.retrieval.speed == 0.3 and not picks.ccg and picks.target == "blue plate"
    assert picks.planner == "point_cloud"
    assert not picks.noise  # a start is the pick and retrieval; noise belongs to the place
    assert pick_config(None, "plates") == CollectionConfig(target="plates")
    default = PvPDemos(SIMULATOR, str(tmp_path))
    assert default.cache_config()["collection"]["retrieval"]["speed"] == 0.15
