"""A plugin is a distribution wherever it is installed: wheels in a fresh venv run each chapter.

The core and every plugin are built as wheels and installed non-editable into a new venv
that sees none of this checkout (third-party packages come from the development venv
through a ``.pth`` line, since installing torch again is minutes of download). Each
chapter's quick evaluation then runs there, from a folder outside the repo, so configs,
shipped weights and entry points must all come from the installed packages.

This is also the suite's one run of ``robossl experiment=ggik/shipped`` (the second half of
``make demo``), run the way a user runs it: the real CLI, from a folder outside the
repository, the weights named by ``model.pretrained`` and found inside the installed package.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PLUGINS = sorted(p.parent for p in (REPO / "plugins").glob("*/pyproject.toml"))


def run(*args: str, **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(args, capture_output=True, text=True, **kwargs)
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return result


def source_copy(project: Path, into: Path) -> Path:
    """A copy of a distribution's sources, so building leaves no build/ in the checkout."""
    skip = shutil.ignore_patterns("build", "tests", "*.egg-info", "__pycache__")
    return Path(shutil.copytree(project, into / project.name, symlinks=True, ignore=skip))


@pytest.fixture(scope="module")
def wheels(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("wheels")
    core = root / "core"
    core.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, core)
    for name in ("platform", "conf"):
        source_copy(REPO / name, core)
    sources = [core, *(source_copy(p, root) for p in PLUGINS)]
    pip = [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation"]
    run(*pip, "-w", str(root / "dist"), *map(str, sources))
    return sorted((root / "dist").glob("*.whl"))


@pytest.fixture(scope="module")
def fresh_python(wheels, tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("fresh") / "venv"
    run(sys.executable, "-m", "venv", "--without-pip", str(venv))
    python = venv / "bin" / "python"
    target = Path(
        run(str(python), "-c", "import site; print(site.getsitepackages()[0])").stdout.strip()
    )
    run(
        sys.executable,
        "-m",
        "pip",
        "install",
        "--quiet",
        "--no-deps",
        "--target",
        str(target),
        *map(str, wheels),
    )
    (target / "zz_third_party.pth").write_text(f"{third_party_view(venv.parent / 'deps')}\n")
    return python


def third_party_view(folder: Path) -> Path:
    """The dev venv's packages as links, less this project's own (editable) distributions."""
    folder.mkdir()
    for entry in Path(site.getsitepackages()[0]).iterdir():
        name = entry.name.lower()
        if not name.startswith(("robossl", "__editable__", "_robossl")) and entry.suffix != ".pth":
            (folder / entry.name).symlink_to(entry)
    return folder


def test_wheels_ship_configs_templates_weights_and_the_hydra_plugin(wheels):
    names = {name for wheel in wheels for name in zipfile.ZipFile(wheel).namelist()}
    assert {
        "robossl/conf/config.yaml",
        "robossl/conf/trainer/ddp.yaml",
        "robossl/templates/plugin/pyproject.toml.tmpl",
        "hydra_plugins/robossl_searchpath/__init__.py",
        "robossl_ggik/weights/panda.ckpt",
        "robossl_robots/data/panda_arm.urdf",
        "robossl_ggik/conf/experiment/ggik/shipped.yaml",
        "robossl_ssm/conf/experiment/ssm/quick.yaml",
    } <= names
    assert len(wheels) == 1 + len(PLUGINS)


def robossl(python: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["ROBOSSL_CACHE"] = str(cwd / "cache")
    return run(str(python), "-m", "robossl.cli", *args, cwd=cwd, env=env, timeout=600)


def assert_shipped_panda_model_beats_random(m: dict[str, float]) -> None:
    """``experiment=ggik/shipped``'s metrics: the shipped Panda model, far from random."""
    ours, rand = "eval/ggik.accuracy/", "eval/ggik.accuracy/random/"
    assert m[ours + "pos_err_mm_mean"] < 0.5 * m[rand + "pos_err_mm_mean"]
    assert m[ours + "pos_err_mm_min"] < 0.5 * m[rand + "pos_err_mm_min"]  # best of 32 samples
    assert m[ours + "rot_err_deg_mean"] < 0.5 * m[rand + "rot_err_deg_mean"]
    # trained inside the datasheet limits, its samples respect them more often than chance
    within = m["eval/ggik.joint_limits/within_limits_rate"]
    assert within > 1.5 * m["eval/ggik.joint_limits/uniform_within_rate"]


def test_installed_wheels_run_each_chapter_from_outside_the_repo(fresh_python, tmp_path):
    where = robossl(fresh_python, tmp_path, "plugins", "check").stdout
    assert "robossl-ggik" in where and "robossl-ssm" in where and "broken" not in where
    listed = robossl(fresh_python, tmp_path, "plugins", "list", "--json", "--kind", "library")
    libraries = {(row["kind"], row["distribution"]) for row in json.loads(listed.stdout)}
    assert ("library", "robossl-robots") in libraries  # the table may cut names to fit
    origin = run(
        str(fresh_python),
        "-c",
        "import robossl, robossl_ggik; print(robossl.__file__, robossl_ggik.__file__)",
    )
    assert str(REPO) not in origin.stdout  # the wheels' copies, not this checkout

    ggik = tmp_path / "ggik"
    robossl(
        fresh_python,
        tmp_path,
        "experiment=ggik/shipped",
        f"hydra.run.dir={ggik}",
        "dataset.num_train=64",
        "dataset.num_val=100",
        "evaluators.ggik.accuracy.num_problems=100",
    )
    assert_shipped_panda_model_beats_random(json.loads((ggik / "metrics.json").read_text()))

    ssm = tmp_path / "ssm"
    robossl(
        fresh_python,
        tmp_path,
        "experiment=ssm/quick",
        f"hydra.run.dir={ssm}",
        "dataset.num_episodes=12",
        "trainer.max_epochs=1",
        "evaluators=[ssm_prediction]",
        "evaluators.ssm.prediction.max_batches=1",
    )
    psnr = json.loads((ssm / "metrics.json").read_text())[
        "eval/ssm.prediction/clean/heteroscedastic/psnr"
    ]
    assert psnr > 0
