"""robossl.sim: the simulator spec, episode seeds and the worker pool, on real processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import sim_workers

from robossl.errors import ConfigError
from robossl.sim import SimulatorSpec, WorkerError, episode_seed, map_episodes, worker_layout


def test_spec_checks_keywords_and_variants_and_keys_by_value():
    spec = SimulatorSpec.of(sim_workers.make_counter, scale=2)
    assert spec().scale == 2.0 and spec(scale=3.0).scale == 3.0
    variant = spec.with_(scale=0.5)
    assert variant().scale == 0.5 and spec().scale == 2.0
    assert spec.cache_key() == {
        "simulator": "sim_workers:make_counter",
        "kwargs": {"scale": 2.0},
    }
    assert variant.cache_key() != spec.cache_key()
    with pytest.raises(ConfigError, match="scal"):
        SimulatorSpec.of(sim_workers.make_counter, scal=2)
    with pytest.raises(ConfigError, match="scale"):
        spec.with_(scale="big")


def test_episode_seeds_are_distinct_streams_of_the_collection_seed():
    seeds = {episode_seed(0, k) for k in range(100)} | {episode_seed(1, k) for k in range(100)}
    assert len(seeds) == 200 and episode_seed(3, 7) == episode_seed(3, 7)


@pytest.mark.parametrize(
    "requested, cores, layout", [(2, 2, (2, 1)), (4, 2, (2, 1)), (2, 8, (2, 4)), (3, 8, (3, 2))]
)
def test_workers_times_threads_never_exceed_the_cores(requested, cores, layout):
    assert worker_layout(requested, cores) == layout


def test_results_come_in_item_order_and_do_not_depend_on_the_workers():
    spec = SimulatorSpec.of(sim_workers.make_counter, scale=2, cores=2)
    here = list(map_episodes(spec, sim_workers.keep, sim_workers.draw, range(12), workers=0))
    pooled = list(map_episodes(spec, sim_workers.keep, sim_workers.draw, range(12), workers=2))
    assert pooled == here and len(set(here)) == 12


def test_worker_threads_are_the_cores_split_between_workers():
    spec = SimulatorSpec.of(sim_workers.make_counter, cores=2)
    assert set(map_episodes(spec, sim_workers.keep, sim_workers.threads, range(4), 2)) == {"1"}
    single = SimulatorSpec.of(sim_workers.make_counter, cores=2)
    assert set(map_episodes(single, sim_workers.keep, sim_workers.threads, range(2), 1)) == {"2"}


def test_a_worker_error_is_one_paragraph_naming_the_item():
    spec = SimulatorSpec.of(sim_workers.make_counter, cores=2)
    with pytest.raises(WorkerError) as caught:
        list(map_episodes(spec, sim_workers.keep, sim_workers.fail_on_three, range(6), 2))
    message = str(caught.value)
    assert "item 3" in message and "ZeroDivisionError: episode three" in message
    assert "sim_workers.py" in message and "\n" not in message


def test_a_config_error_in_a_worker_reaches_the_caller_as_itself():
    spec = SimulatorSpec.of(sim_workers.make_counter, cores=2)
    with pytest.raises(ConfigError, match="no object of this scene"):
        list(map_episodes(spec, sim_workers.keep, sim_workers.refuse, range(2), 2))


def test_a_broken_environment_fails_the_first_episode_not_the_pool():
    spec = SimulatorSpec(sim_workers.make_counter, {"scale": 1.0, "pid_dir": "/nonexistent/x"})
    with pytest.raises(WorkerError, match="building the worker's environment"):
        list(map_episodes(spec, sim_workers.keep, sim_workers.draw, range(2), 2))


PARENT = """
import sys
from robossl.sim import SimulatorSpec, map_episodes
import sim_workers
spec = SimulatorSpec.of(sim_workers.make_counter, pid_dir=sys.argv[1], cores=2)
for _ in map_episodes(spec, sim_workers.keep, sim_workers.stuck, iter(int, 1), 2):
    pass
"""


def _start_parent(tmp_path: Path) -> tuple[subprocess.Popen, list[int]]:
    """A process running an endless pooled collection, once both its workers are up."""
    env = {**os.environ, "PYTHONPATH": str(Path(sim_workers.__file__).parent)}
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(PARENT), str(tmp_path)],
        env=env,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("*.pid"))) < 2:
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, "the workers never started"
        time.sleep(0.05)
    return proc, [int(p.stem) for p in tmp_path.glob("*.pid")]


def _gone(pids: list[int]) -> bool:
    """Whether every pid has exited (a zombie awaiting its reaper counts as exited)."""
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except FileNotFoundError:
            continue
        if state != "Z":
            return False
    return True


def _wait_until_gone(pids: list[int]) -> bool:
    deadline = time.monotonic() + 30
    while not _gone(pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return _gone(pids)


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal is Linux")
def test_sigkill_of_the_parent_ends_its_workers(tmp_path):
    proc, workers = _start_parent(tmp_path)
    proc.kill()
    proc.wait()
    assert _wait_until_gone(workers), f"workers {workers} outlived their killed parent"
    assert "Traceback" not in proc.stderr.read()


@pytest.mark.slow
def test_sigterm_of_the_parent_stops_the_pool_with_the_resume_line(tmp_path):
    proc, workers = _start_parent(tmp_path)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "stopped by SIGTERM" in err and "Run the same command again" in err
    assert _wait_until_gone(workers)
    assert "BrokenPipeError" not in err and "leaked semaphore" not in err


def test_sigterm_handler_is_restored_after_the_pool():
    before = signal.getsignal(signal.SIGTERM)
    spec = SimulatorSpec.of(sim_workers.make_counter, cores=2)
    assert list(map_episodes(spec, sim_workers.keep, sim_workers.slow, range(2), 2)) == [0, 1]
    assert signal.getsignal(signal.SIGTERM) is before


def test_a_sigterm_while_the_pool_starts_its_workers_is_held_until_they_have_started():
    """Raising mid-start would cut a spawned child's bootstrap data (an EOFError traceback)."""
    from robossl.errors import RunInterrupted
    from robossl.sim import _SigtermWatch

    watch = _SigtermWatch()
    watch.install()
    try:
        with watch.deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)  # the handler runs between bytecodes: it must not raise here
        assert watch.received
        with pytest.raises(RunInterrupted, match="stopped by SIGTERM"):
            watch.check()
    finally:
        watch.restore()
