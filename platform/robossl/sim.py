"""Simulators as the core hands them to plugins: a spec, episode seeds and one worker pool.

- :class:`SimulatorSpec` is what a plugin receives for its ``simulator`` parameter: the
  simulator plugin and its validated keyword arguments. Each call makes a fresh
  ``dm_env.Environment``; ``with_(...)`` gives a variant (checked like the config);
  ``cache_key()`` describes it for a dataset cache entry's name.
- :func:`episode_seed` gives episode ``k`` of a collection its own random stream, so an
  episode is a pure function of ``(seed, k)`` whatever the number of workers.
- :func:`map_episodes` runs episodes on spawned worker processes, each holding one
  environment. Workers times threads per worker never exceed the cores the run's
  ``threads`` setting allows; a worker's error reaches the caller as one paragraph; a
  SIGTERM of the parent stops the pool and raises :class:`~robossl.errors.RunInterrupted`,
  and a parent that dies (SIGKILL included) takes its workers with it at once.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

from robossl.errors import ConfigError, RobosslError, RunInterrupted
from robossl.validation import check_kwargs

__all__ = ["SimulatorSpec", "WorkerError", "episode_seed", "map_episodes", "worker_layout"]

log = logging.getLogger(__name__)

State = TypeVar("State")
Result = TypeVar("Result")

_THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@dataclass(frozen=True)
class SimulatorSpec:
    """A simulator plugin with its validated keyword arguments.

    Attributes:
        target: the plugin's factory (returns a fresh ``dm_env.Environment``).
        kwargs: its keyword arguments, already checked against its signature.
        name: the config key or plugin name, for messages (``"simulator"``).
        cores: the CPU cores the run lets its simulation use (the runner sets it from the
            ``threads`` setting; None: every core this process may run on).
            :func:`map_episodes` never runs more worker threads than this.
    """

    target: Callable[..., Any]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    name: str = "simulator"
    cores: int | None = None

    def __post_init__(self) -> None:
        from robossl.threads import usable_cores

        object.__setattr__(self, "kwargs", dict(self.kwargs))
        if self.cores is None:
            object.__setattr__(self, "cores", usable_cores())
        if self.cores < 1:
            raise ConfigError(f"{self.name}: cores={self.cores}; a simulation needs one or more")

    @classmethod
    def of(
        cls,
        target: Callable[..., Any],
        /,
        *,
        name: str = "simulator",
        cores: int | None = None,
        **kwargs: Any,
    ) -> SimulatorSpec:
        """The spec of ``target(**kwargs)``, its keywords checked as a config node's."""
        return cls(target, check_kwargs(target, kwargs, name), name, cores)

    def __call__(self, **overrides: Any) -> Any:
        """A fresh environment, with ``overrides`` replacing some of the keyword arguments."""
        return self.target(**self._merged(overrides))

    def with_(self, **overrides: Any) -> SimulatorSpec:
        """This spec with ``overrides`` replacing some keyword arguments (checked)."""
        return SimulatorSpec(self.target, self._merged(overrides), self.name, self.cores)

    def cache_key(self) -> dict[str, Any]:
        """A plain description (factory path and arguments), stable across processes."""
        module = getattr(self.target, "__module__", "?")
        qualname = getattr(self.target, "__qualname__", repr(self.target))
        return {"simulator": f"{module}:{qualname}", "kwargs": dict(self.kwargs)}

    def _merged(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        if not overrides:
            return dict(self.kwargs)
        return {**self.kwargs, **check_kwargs(self.target, overrides, self.name)}


def episode_seed(seed: int, episode: int) -> int:
    """The seed of episode ``episode`` of a collection seeded ``seed`` (independent streams)."""
    import numpy as np

    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


class WorkerError(RobosslError):
    """A simulation worker raised; the message names the item and the worker's error."""


def worker_layout(requested: int, cores: int) -> tuple[int, int]:
    """``(workers, threads per worker)`` for ``requested`` workers within ``cores`` cores.

    More workers than cores only adds contention, so the pool shrinks to ``cores``; the
    cores left over go to each worker's threads (``workers * threads <= cores``).
    """
    workers = max(1, min(requested, cores))
    return workers, max(1, cores // workers)


def map_episodes(
    spec: SimulatorSpec,
    init: Callable[[Any], State],
    run: Callable[[State, Any], Result],
    items: Iterable[Any],
    workers: int,
) -> Iterator[Result]:
    """``run(state, item)`` for each item, in order; ``state = init(spec())`` once per worker.

    Args:
        spec: the simulator; each worker builds one environment from it.
        init: builds a worker's state from its environment (module-level, picklable).
        run: one episode (module-level, picklable); ``item`` is usually an episode seed.
        items: what to run, possibly endless (results are produced as they are consumed).
        workers: worker processes (0: run here, in this process).

    Raises:
        WorkerError: a worker's ``init`` or ``run`` raised (a :class:`ConfigError` raised
            there is re-raised as itself: it already says what to fix).
        RunInterrupted: SIGTERM reached this process; the pool was stopped first.
    """
    if workers == 0:
        state = init(spec())
        for item in items:
            yield run(state, item)
        return
    count, threads = worker_layout(workers, spec.cores)
    if count < workers:
        log.info("%s: %d of %d workers fit %d core(s)", spec.name, count, workers, spec.cores)
    yield from _pooled(spec, init, run, items, count, threads)


def _pooled(spec, init, run, items, count, threads) -> Iterator[Any]:
    import multiprocessing as mp

    watch = _SigtermWatch()
    watch.install()
    pool = None
    try:
        with _thread_environment(threads), watch.deferred():
            # spawn: a forked child would inherit this process's OpenGL/EGL state.
            pool = mp.get_context("spawn").Pool(
                count, _start_worker, (spec, init, run, threads, os.getpid())
            )
        watch.check()
        for status, payload in pool.imap(_run_item, items):
            if status != "ok":
                _raise_failure(payload, spec)
            watch.done += 1
            yield payload
            watch.check()
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
        watch.restore()


class _SigtermWatch:
    """SIGTERM while episodes run: stop at once with the training runs' message and status."""

    def __init__(self) -> None:
        self.previous: Any = None
        self.installed = False
        self.received = False
        self.holding = False
        self.done = 0

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        """Hold a SIGTERM until the block ends: raising while the pool starts a worker would
        cut the data a spawned child is still reading, and it would print a traceback."""
        self.holding = True
        try:
            yield
        finally:
            self.holding = False

    def install(self) -> None:
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGTERM, self._handle)
            self.installed = True

    def _handle(self, signum: int, frame: Any) -> None:
        self.received = True
        if not self.holding:
            self.check()

    def check(self) -> None:
        if self.received:
            raise RunInterrupted(
                f"Simulation was stopped by SIGTERM after {self.done} episode(s); its worker "
                "processes were ended. Run the same command again (or `robossl resume <run "
                "dir>`) to continue.",
                signal=int(signal.SIGTERM),
            )

    def restore(self) -> None:
        if self.installed:
            signal.signal(signal.SIGTERM, self.previous)
            self.installed = False


@contextlib.contextmanager
def _thread_environment(threads: int) -> Iterator[None]:
    """Thread variables the spawned workers read at import (restored afterwards here)."""
    saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    os.environ.update({name: str(threads) for name in _THREAD_VARIABLES})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


# -- inside a worker process ----------------------------------------------------------------
_worker: tuple[Callable[[Any, Any], Any], Any] | None = None
_worker_failure: dict[str, Any] | None = None


def _start_worker(spec: SimulatorSpec, init, run, threads: int, parent: int) -> None:
    """Tie the worker to its parent, limit its threads, build its state (errors kept)."""
    global _worker, _worker_failure
    _die_with_parent(parent)
    _limit_threads(threads)
    # Ctrl-C goes to the whole process group; the parent alone decides what happens.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _worker = (run, init(spec()))
    except Exception as exc:
        # An initializer that raises makes the pool respawn workers forever: keep the error
        # and report it from the first task instead.
        _worker_failure = _describe_failure(exc, "building the worker's environment")


def _run_item(item: Any) -> tuple[str, Any]:
    if _worker_failure is not None:
        return "error", _worker_failure
    run, state = _worker
    try:
        return "ok", run(state, item)
    except Exception as exc:
        return "error", _describe_failure(exc, f"item {item!r}")


def _describe_failure(exc: Exception, where: str) -> dict[str, Any]:
    """A plain, always picklable account of a worker's exception."""
    frames = traceback.extract_tb(exc.__traceback__)
    at = f" ({frames[-1].filename}:{frames[-1].lineno})" if frames else ""
    return {
        "config": isinstance(exc, ConfigError),
        "error": f"{type(exc).__name__}: {exc}",
        "message": str(exc),
        "where": f"{where}{at}",
    }


def _raise_failure(failure: dict[str, Any], spec: SimulatorSpec) -> None:
    if failure["config"]:
        raise ConfigError(failure["message"])
    raise WorkerError(
        f"A simulation worker of {spec.name} failed on {failure['where']}: {failure['error']}. "
        "The pool was stopped; with `num_workers=0` the collection runs in this process and "
        "shows the whole traceback."
    )


def _die_with_parent(parent: int) -> None:
    """Ask Linux to SIGKILL this worker when its parent dies (no orphans after a SIGKILL)."""
    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _limit_threads(threads: int) -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(threads)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)
