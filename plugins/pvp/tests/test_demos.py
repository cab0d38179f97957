"""The demonstrations file: robomimic layout, one commit per episode, clear errors on bad files."""

import json
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from robossl.errors import ConfigError
from robossl_pvp.demos import DemoFile, DemoWriter, is_valid_demo

ENV_ARGS = {"simulator": "robossl_pvp.tasks:make_dish_rack", "kwargs": {"image_size": 8}}


def episode(steps: int, value: int = 0):
    rgb = np.full((steps, 8, 8, 3), value, np.uint8)
    return {"wrist_rgb": rgb}, np.arange(steps * 7, dtype=np.float32).reshape(steps, 7)


def test_layout_is_robomimic(tmp_path):
    path = tmp_path / "demos.hdf5"
    writer = DemoWriter(path, ENV_ARGS)
    for i, steps in enumerate((3, 5, 4)):
        assert writer.add(*episode(steps, i), attrs={"target": "blue plate"}) == i
    writer.count_failure("dropped")
    writer.count_failure("dropped")
    writer.count_failure("ik_failed")
    with h5py.File(path, "r") as f:
        data = f["data"]
        assert json.loads(data.attrs["env_args"]) == ENV_ARGS
        assert data.attrs["total"] == 12
        assert sorted(data) == ["demo_0", "demo_1", "demo_2"]
        demo = data["demo_1"]
        assert demo.attrs["num_samples"] == 5
        assert demo["obs/wrist_rgb"].shape == (5, 8, 8, 3)
        assert demo["obs/wrist_rgb"].dtype == np.uint8
        assert demo["actions"].dtype == np.float32
        np.testing.assert_array_equal(demo["rewards"][()], [0, 0, 0, 0, 1])
        np.testing.assert_array_equal(demo["dones"][()], [0, 0, 0, 0, 1])
        assert list(f["mask/valid"][()]) == [b"demo_0"]
        assert list(f["mask/train"][()]) == [b"demo_1", b"demo_2"]
    demos = DemoFile(path, {"wrist_rgb": (8, 8, 3)}, action_dim=7)
    assert demos.num_demos == 3 and demos.lengths == [3, 5, 4]
    assert demos.obs_keys == ["wrist_rgb"] and demos.env_args == ENV_ARGS
    assert demos.mask("train") == [1, 2] and demos.mask("valid") == [0]
    assert demos.failures == {"dropped": 2, "ik_failed": 1}
    ep = demos.episode(2)
    assert len(ep) == 4 and ep.attrs["target"] == "blue plate"
    assert (ep.obs["wrist_rgb"] == 2).all()
    np.testing.assert_array_equal(ep.actions, episode(4)[1])


def test_split_depends_on_the_index_alone():
    held = [i for i in range(30) if is_valid_demo(i, 0.1)]
    assert held == [0, 10, 20]
    assert not any(is_valid_demo(i, 0.0) for i in range(30))


def test_rerun_continues_the_count_and_refuses_other_settings(tmp_path):
    path = tmp_path / "demos.hdf5"
    DemoWriter(path, ENV_ARGS).add(*episode(2))
    writer = DemoWriter(path, ENV_ARGS)
    assert writer.num_demos == 1
    assert writer.add(*episode(3)) == 1
    with pytest.raises(ConfigError, match="other settings"):
        DemoWriter(path, {**ENV_ARGS, "kwargs": {"image_size": 16}})


def test_bad_files_are_one_error_naming_the_file(tmp_path):
    path = tmp_path / "demos.hdf5"
    with pytest.raises(ConfigError, match="does not exist"):
        DemoFile(path)
    DemoWriter(path, ENV_ARGS)
    with pytest.raises(ConfigError, match=f"{path}.*zero demonstrations"):
        DemoFile(path)
    writer = DemoWriter(path, ENV_ARGS)
    writer.add(*episode(3))
    with pytest.raises(ConfigError, match="another task's demonstrations"):
        DemoFile(path, {"wrist_rgb": (16, 16, 3)})
    with pytest.raises(ConfigError, match="another task's demonstrations"):
        DemoFile(path, {"agentview_rgb": (8, 8, 3)})
    with pytest.raises(ConfigError, match="7-d actions, expected 3"):
        DemoFile(path, action_dim=3)
    truncated = tmp_path / "truncated.hdf5"
    truncated.write_bytes(path.read_bytes()[:1500])
    with pytest.raises(ConfigError, match=f"{truncated}.*truncated"):
        DemoFile(truncated)
    other = tmp_path / "other.hdf5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(ConfigError, match="not a demonstrations file"):
        DemoFile(other)


WRITER_LOOP = """
import sys, numpy as np
from robossl_pvp.demos import DemoWriter
writer = DemoWriter(sys.argv[1], {"simulator": "test"})
rgb = np.zeros((40, 64, 64, 3), np.uint8)
while True:
    writer.add({"wrist_rgb": rgb}, np.zeros((40, 7), np.float32))
    print(writer.num_demos, flush=True)
"""


def test_sigkill_keeps_every_committed_episode(tmp_path):
    """Kill a writer at a random point of its loop: every reported commit reads back."""
    path = tmp_path / "demos.hdf5"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER_LOOP, str(path)], stdout=subprocess.PIPE, text=True
    )
    committed = 0
    while committed < 5:
        committed = int(proc.stdout.readline())
    time.sleep(0.013)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    demos = DemoFile(path, {"wrist_rgb": (64, 64, 3)})
    assert demos.num_demos >= committed
    for i in range(demos.num_demos):
        assert len(demos.episode(i)) == 40
    writer = DemoWriter(path, {"simulator": "test"})
    assert writer.add({"wrist_rgb": np.zeros((1, 64, 64, 3), np.uint8)}, np.zeros((1, 7))) == (
        demos.num_demos
    )


def test_a_commit_waits_for_a_reader_of_another_process_to_let_go(tmp_path):
    # HDF5 locks a file while a process has it open; a reader watching the progress must
    # delay the next commit, not stop the collection.
    path = tmp_path / "demos.hdf5"
    writer = DemoWriter(path, ENV_ARGS)
    writer.add(*episode(2))
    hold = (
        "import sys, time, h5py\n"
        "with h5py.File(sys.argv[1], 'r'):\n"
        "    print('open', flush=True)\n"
        "    time.sleep(1.0)\n"
    )
    reader = subprocess.Popen([sys.executable, "-c", hold, str(path)], stdout=subprocess.PIPE)
    assert reader.stdout.readline().strip() == b"open"
    assert writer.add(*episode(3)) == 1
    assert reader.wait(timeout=30) == 0
    assert DemoFile(path).num_demos == 2
