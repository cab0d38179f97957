"""pvp.demos: collection that survives SIGKILL, continues on rerun, caches and serves windows."""

import functools
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl_pvp.dataset import PvPDemos
from robossl_pvp.demos import DemoFile
from robossl_pvp.tasks import make_dish_rack

SIMULATOR = functools.partial(make_dish_rack, num_plates=1, image_size=32, random_state=0)

COLLECT = """
import functools, sys
from robossl_pvp.dataset import PvPDemos
from robossl_pvp.tasks import make_dish_rack
simulator = functools.partial(make_dish_rack, num_plates=1, image_size=32, random_state=0)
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
