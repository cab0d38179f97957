"""Fixtures that install real plugin distributions into temporary folders.

``pip install --target`` builds and installs a distribution the way a user would,
but into a folder that only the test's processes see (through PYTHONPATH), so the
venv stays untouched and parallel test workers never collide.
"""

from __future__ import annotations

import importlib
import textwrap
from pathlib import Path

import pytest
from cli_runner import pip_install_target

from robossl import registry
from robossl.scaffold import scaffold

BAD_PLUGIN = {
    "pyproject.toml": """
        [build-system]
        requires = ["setuptools>=69"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "robossl-badplugins"
        version = "0.0.1"
        description = "Deliberately broken plugins for the core's tests."

        [project.entry-points."robossl.models"]
        "bad.import" = "robossl_badplugins.broken:Model"
        "bad.init" = "robossl_badplugins.parts:RaisingModel"
        "coretest.regressor" = "robossl_badplugins.parts:RaisingModel"

        [project.entry-points."robossl.evaluators"]
        "bad.kind" = "robossl_badplugins.parts:not_a_class"
        "bad.raises" = "robossl_badplugins.parts:RaisingEvaluator"
        "bad.needs" = "robossl_badplugins.parts:Undeclared"

        [project.entry-points."robossl.commands"]
        echo = "robossl_badplugins.echo"

        [tool.setuptools]
        packages = ["robossl_badplugins"]
    """,
    "robossl_badplugins/__init__.py": '"""Broken on purpose."""\n',
    "robossl_badplugins/broken.py": '''
        """A plugin whose dependency is missing."""
        import robossl_badplugins.missing_dependency  # noqa: F401


        class Model:
            """Never importable."""
    ''',
    "robossl_badplugins/echo.py": '''
        """Print the arguments back: a plugin command for the core's tests."""


        def main(argv):
            print("echo:", " ".join(argv))
            return 3
    ''',
    "robossl_badplugins/parts.py": '''
        """Plugins that fail in each way the core must report."""
        import lightning

        from robossl.evaluation import Needs


        class RaisingModel(lightning.LightningModule):
            """Raises while being built."""

            def __init__(self, **kwargs):
                raise RuntimeError("model refuses to be built")


        class Undeclared:
            """An evaluator that does not say what it needs of a run."""

            def __call__(self, ctx):
                return {}


        def not_a_class(ctx):
            """An evaluator of the wrong kind: a function, not a class."""
            return {}


        class RaisingEvaluator:
            """Raises when called."""

            needs = Needs()

            def __call__(self, ctx):
                raise ValueError("evaluator exploded on purpose")
    ''',
}


LIBRARY = {
    "pyproject.toml": """
        [build-system]
        requires = ["setuptools>=69"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "robossl-corelib"
        version = "0.0.2"
        description = "Shared code for the core's tests: a library, no entry points."
        dependencies = ["robossl"]

        [tool.setuptools]
        packages = ["robossl_corelib"]
    """,
    "robossl_corelib/__init__.py": '"""Helpers other plugins import."""\n',
}

#: Needs robossl only for an extra and has no entry points: not a robossl library.
OPTIONAL_USER = {
    "pyproject.toml": """
        [build-system]
        requires = ["setuptools>=69"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "robossl-optional-user"
        version = "0.0.1"

        [project.optional-dependencies]
        robossl = ["robossl"]

        [tool.setuptools]
        packages = ["robossl_optional_user"]
    """,
    "robossl_optional_user/__init__.py": '"""Uses robossl when it is there."""\n',
}


def _write_tree(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")


@pytest.fixture(scope="session")
def plugin_site(tmp_path_factory) -> Path:
    """A folder holding the scaffolded plugin ``coretest`` (built as a wheel, real install)."""
    root = tmp_path_factory.mktemp("plugins")
    source = scaffold("coretest", root / "src")
    site = root / "site"
    pip_install_target(source, site)
    return site


@pytest.fixture(scope="session")
def bad_site(tmp_path_factory) -> Path:
    """A folder holding ``robossl-badplugins``: broken import, wrong kind, raising plugins."""
    root = tmp_path_factory.mktemp("bad")
    _write_tree(root / "src", BAD_PLUGIN)
    site = root / "site"
    pip_install_target(root / "src", site)
    return site


@pytest.fixture(scope="session")
def library_site(tmp_path_factory) -> Path:
    """A folder holding ``robossl-corelib`` (a library) and ``robossl-optional-user``."""
    root = tmp_path_factory.mktemp("library")
    site = root / "site"
    for name, files in (("corelib", LIBRARY), ("optional", OPTIONAL_USER)):
        _write_tree(root / name, files)
        pip_install_target(root / name, site)
    return site


@pytest.fixture
def run_in_process(plugin_site, in_process_sites, tmp_path):
    """Compose the real config with overrides and call ``robossl.runner.run`` in this process.

    Returns the run dir (errors propagate); much faster than a CLI subprocess, for the
    checks that need a composed run but no process boundary.
    """
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from robossl.runner import run

    in_process_sites(plugin_site)
    counter = iter(range(1000))

    def _run(*overrides: str):
        out = tmp_path / f"run{next(counter)}"
        paths = [f"paths.output_dir={out}", f"paths.cache_dir={tmp_path / 'cache'}"]
        with initialize_config_module(config_module="robossl.conf", version_base="1.3"):
            cfg = compose("config", overrides=[*overrides, *paths])
        run(cfg)
        return out

    yield _run
    GlobalHydra.instance().clear()


@pytest.fixture
def in_process_sites(monkeypatch):
    """Make plugin folders importable in this process (for compose/registry tests)."""

    def add(*sites: Path) -> None:
        for site in sites:
            monkeypatch.syspath_prepend(str(site))
        importlib.invalidate_caches()
        registry.clear_cache()

    yield add
    registry.clear_cache()
