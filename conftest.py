"""Suite-wide settings: headless rendering, one intra-op thread per test worker, and the
``slow`` marker applied by what a test does.

The suite runs as two xdist workers on two cores; a second torch thread per worker only
adds contention (3-5x slower small ops here). Subprocesses inherit both variables.

``slow`` (``make test-fast`` deselects it) is put on every test that starts another
process: the real CLI, a fresh interpreter, ``pip`` building a wheel, a ``spawn`` worker;
and on every test that runs the platform's whole run (``robossl.runner.run``: build, fit,
evaluate). It is found in the test's code, the fixtures it uses and the test-side helpers
either calls (functions defined in ``tests/`` folders, ``cli_runner`` included), so a new
test that starts the CLI is slow without anyone marking it. Tests slow for other reasons
(long simulations, training in the test's own loop) carry ``@pytest.mark.slow`` themselves.
"""

import functools
import inspect
import os
import types
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402  (after the thread setting, which torch reads at import)

torch.set_num_threads(1)

#: Where the functions and classes that start another process live.
_PROCESS_MODULES = ("subprocess", "multiprocessing", "concurrent.futures.process")


def _starts_a_process(obj: object) -> bool:
    """``subprocess``, ``multiprocessing`` or a process pool, or one of their functions."""
    name = obj.__name__ if isinstance(obj, types.ModuleType) else getattr(obj, "__module__", "")
    return isinstance(name, str) and name.startswith(_PROCESS_MODULES)


@functools.cache
def _whole_run() -> tuple[object, object]:
    """``robossl.runner`` and its ``run``: a test that calls it builds, trains, evaluates."""
    from robossl import runner

    return runner, runner.run


def _code_names(code: types.CodeType) -> set[str]:
    """Global and attribute names a code object uses, nested functions and lambdas included."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def _is_test_code(obj: object) -> bool:
    """A function written in a ``tests`` folder (a test module, a conftest, ``cli_runner``)."""
    if not isinstance(obj, types.FunctionType):
        return False
    path = Path(obj.__code__.co_filename)
    return "tests" in path.parts and "site-packages" not in path.parts


def _starts_process_or_run(func: object, seen: set[int]) -> bool:
    """True if ``func``, or a test-side helper it calls, starts a process or a whole run."""
    func = inspect.unwrap(func)
    if id(func) in seen or not isinstance(func, types.FunctionType):
        return False
    seen.add(id(func))
    names = _code_names(func.__code__)
    runner, run = _whole_run()
    for name in names:
        obj = func.__globals__.get(name)
        if obj is None:
            continue
        if _starts_a_process(obj) or obj is run or (obj is runner and "run" in names):
            return True
        if _is_test_code(obj) and _starts_process_or_run(obj, seen):
            return True
    return False


def _is_slow(item: pytest.Item) -> bool:
    seen: set[int] = set()
    if _starts_process_or_run(getattr(item, "function", None), seen):
        return True
    fixtures = getattr(item, "_fixtureinfo", None)
    for defs in fixtures.name2fixturedefs.values() if fixtures else ():
        if any(_starts_process_or_run(d.func, seen) for d in defs if _is_test_code(d.func)):
            return True
    return False


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark ``slow`` every test that starts a process or a whole run (module docstring)."""
    for item in items:
        if item.get_closest_marker("slow") is None and _is_slow(item):
            item.add_marker(pytest.mark.slow)
