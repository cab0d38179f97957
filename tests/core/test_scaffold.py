"""``robossl new-plugin``: the scaffold installs editable, is listed and runs on first try."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from cli_runner import robossl

from robossl.errors import ConfigError
from robossl.scaffold import scaffold

REPO = Path(__file__).resolve().parents[2]
NAME = "scaffoldcheck"


def pip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True)


@pytest.fixture
def installed_scaffold(tmp_path):
    pip("uninstall", "-y", f"robossl-{NAME}")
    result = subprocess.run(
        [sys.executable, "-m", "robossl.cli", "new-plugin", NAME, "--dir", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    folder = tmp_path / NAME
    install = pip("install", "--quiet", "--no-deps", "--no-build-isolation", "-e", str(folder))
    assert install.returncode == 0, install.stderr
    yield folder
    pip("uninstall", "-y", f"robossl-{NAME}")


def test_scaffold_is_listed_runs_and_passes_its_own_test(installed_scaffold, tmp_path):
    folder = installed_scaffold
    expected = [
        "pyproject.toml",
        "README.md",
        f"robossl_{NAME}/data/toy.py",
        f"robossl_{NAME}/models/regressor.py",
        f"robossl_{NAME}/sim/slider.py",
        f"robossl_{NAME}/evaluators/mse.py",
        f"robossl_{NAME}/conf/experiment/{NAME}/quick.yaml",
        f"robossl_{NAME}/conf/simulator/{NAME}_slider.yaml",
        f"tests/test_{NAME}.py",
        "docs/results.md",
        "benchmarks/slider_steps.py",
    ]
    assert all((folder / rel).is_file() for rel in expected)

    listed = robossl(["plugins", "list", "--json"], tmp_path)
    names = {(i["kind"], i["name"]) for i in json.loads(listed.stdout)}
    assert {
        ("model", f"{NAME}.regressor"),
        ("dataset", f"{NAME}.toy"),
        ("simulator", f"{NAME}.slider"),
        ("evaluator", f"{NAME}.mse"),
        ("config", NAME),
    } <= names

    run = robossl([f"experiment={NAME}/quick", "trainer.max_epochs=2"], tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    (metrics_file,) = (tmp_path / "outputs").rglob("metrics.json")
    assert json.loads(metrics_file.read_text())[f"eval/{NAME}.mse/r2"] > 0.0

    own = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(folder / "tests")],
        capture_output=True,
        text=True,
        cwd=folder,
    )
    assert own.returncode == 0, own.stdout[-2000:]


@pytest.mark.parametrize("bad", ["Bad-Name", "1abc", "with space", ""])
def test_bad_names_are_refused(tmp_path, bad):
    with pytest.raises(ConfigError, match="lowercase identifier"):
        scaffold(bad, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_existing_folder_is_never_overwritten(tmp_path):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "mine.txt").write_text("keep")
    with pytest.raises(ConfigError, match="already exists"):
        scaffold("taken", tmp_path)
    assert (tmp_path / "taken" / "mine.txt").read_text() == "keep"
