"""Suite-wide settings: headless rendering, one intra-op thread per test worker, and the
``slow`` marker applied by what a test does.

The suite runs as two xdist workers on two cores; a second torch thread per worker only
adds contention (3-5x slower small ops here). Subprocesses inherit both variables.

``slow`` (``make test-fast`` deselects it) is put on every test that starts another
process (the real CLI, a fresh interpreter, ``pip`` building a wheel, a ``spawn`` worker),
runs the platform's whole run (``robossl.runner.run``: build, fit, evaluate) or fits a
Lightning ``Trainer``. It is found in the test's code, the fixtures it uses and the
test-side helpers either calls (functions defined in ``tests/`` folders, ``cli_runner``
included), so a new test that starts the CLI or trains is slow without anyone marking it.
Tests slow for other reasons (long simulations, a chapter's own training loop) carry
``@pytest.mark.slow`` themselves.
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


def _is_lightning(obj: object) -> bool:
    """The ``lightning`` package (``import lightning as L``) or its ``Trainer``."""
    name = obj.__name__ if isinstance(obj, types.ModuleType) else getattr(obj, "__module__", "")
    return (
        isinstance(name, str)
        and name in {"lightning", "lightning.pytorch"}
        or (isinstance(obj, type) and obj.__name__ == "Trainer" and name.startswith("lightning"))
    )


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


def _uses(func: object, names: set[str], objects: dict[int, object], seen: set[int]) -> None:
    """Add the names ``func`` uses, and the globals they are, recursing into test code."""
    func = inspect.unwrap(func)
    if not isinstance(func, types.FunctionType) or id(func) in seen:
        return
    seen.add(id(func))
    own = _code_names(func.__code__)
    names |= own
    for name in own:
        obj = func.__globals__.get(name)
        if obj is not None:
            objects[id(obj)] = obj
            if _is_test_code(obj):
                _uses(obj, names, objects, seen)


def starts_a_process_runs_or_trains(*functions: object) -> bool:
    """Whether these functions (a test and its fixtures), or the test-side helpers they call,
    start a process, call ``robossl.runner.run`` or fit a Lightning ``Trainer``."""
    names: set[str] = set()
    objects: dict[int, object] = {}
    seen: set[int] = set()
    for func in functions:
        _uses(func, names, objects, seen)
    runner, run = _whole_run()
    used = objects.values()
    return (
        any(_starts_a_process(obj) for obj in used)
        or any(obj is run for obj in used)
        or ("run" in names and any(obj is runner for obj in used))
        or ("fit" in names and any(_is_lightning(obj) for obj in used))
    )


def _is_slow(item: pytest.Item) -> bool:
    fixtures = getattr(item, "_fixtureinfo", None)
    defs = [d for ds in fixtures.name2fixturedefs.values() for d in ds] if fixtures else []
    own = [d.func for d in defs if _is_test_code(inspect.unwrap(d.func))]
    return starts_a_process_runs_or_trains(getattr(item, "function", None), *own)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark ``slow`` every test that starts a process or a whole run (module docstring)."""
    for item in items:
        if item.get_closest_marker("slow") is None and _is_slow(item):
            item.add_marker(pytest.mark.slow)
