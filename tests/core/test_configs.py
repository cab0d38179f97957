"""The config tree composes as documented: groups, plugin search path, experiments, evaluators."""

from __future__ import annotations

import pytest
import yaml
from cli_runner import robossl
from conftest import pip_install_target
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra

from robossl.scaffold import scaffold


@pytest.fixture
def composed(plugin_site, in_process_sites):
    in_process_sites(plugin_site)

    def _compose(*overrides: str):
        with initialize_config_module(config_module="robossl.conf", version_base="1.3"):
            return compose("config", overrides=list(overrides), return_hydra_config=True)

    yield _compose
    GlobalHydra.instance().clear()


def test_primary_config_has_core_keys_and_groups(composed):
    cfg = composed()
    assert cfg.seed == 0 and cfg.fit is True and cfg.ckpt is None
    assert cfg.optimized_metric == "val/loss"
    assert cfg.trainer._target_ == "lightning.Trainer"
    assert cfg.logger._target_ == "robossl.tensorboard.RunLogger"  # a TensorBoardLogger
    assert cfg.hydra.job.chdir is False
    from omegaconf import OmegaConf

    run_dir = OmegaConf.to_container(cfg.hydra.run, resolve=False)["dir"]
    assert "%f" in run_dir  # microsecond stamps: runs started in one second never collide


def test_experiment_overrides_globally_and_selects_plugin_groups(composed):
    cfg = composed("experiment=coretest/quick")
    assert cfg.model.name == "coretest.regressor" and cfg.dataset.name == "coretest.toy"
    assert cfg.trainer.max_epochs == 5
    assert cfg.optimized_metric == "eval/coretest.mse/mse"
    assert list(cfg.evaluators) == ["coretest"] and list(cfg.evaluators.coretest) == ["mse"]


def test_evaluator_selection_merges_into_a_mapping(composed):
    cfg = composed("evaluators=[coretest_mse]", "evaluators.coretest.mse.max_points=7")
    assert cfg.evaluators == {"coretest": {"mse": {"name": "coretest.mse", "max_points": 7}}}


@pytest.mark.parametrize("trainer", ["cpu", "gpu", "ddp", "ddp_spawn"])
def test_trainer_variants_compose(composed, trainer):
    cfg = composed(f"trainer={trainer}")
    assert cfg.trainer._target_ == "lightning.Trainer"


@pytest.mark.parametrize(
    ("launcher", "target"),
    [
        ("joblib", "JoblibLauncher"),
        ("submitit_local", "LocalLauncher"),
        ("submitit_slurm", "SlurmLauncher"),
        ("ray", "RayLauncher"),
    ],
)
def test_launchers_compose(composed, launcher, target):
    cfg = composed(f"hydra/launcher={launcher}")
    assert cfg.hydra.launcher._target_.endswith(target)


def test_optuna_search_composes_with_the_plugin_space(composed):
    cfg = composed("hparams_search=coretest_optuna", "experiment=coretest/quick")
    assert cfg.hydra.sweeper._target_.endswith("OptunaSweeper")
    assert "model.lr" in cfg.hydra.sweeper.params


def test_cli_shows_search_path_and_job_config(plugin_site, tmp_path):
    info = robossl(["--info", "searchpath"], tmp_path, plugin_site)
    assert "pkg://robossl_coretest.conf" in info.stdout
    job = robossl(["--cfg", "job", "experiment=coretest/quick"], tmp_path, plugin_site)
    assert job.returncode == 0, job.stderr
    assert yaml.safe_load(job.stdout)["model"]["name"] == "coretest.regressor"


@pytest.fixture(scope="module")
def colliding_site(tmp_path_factory):
    """Two scaffolded plugins that both ship ``model/shared.yaml``, installed side by side."""
    root = tmp_path_factory.mktemp("collide")
    site = root / "site"
    for name in ("alpha", "beta"):
        source = scaffold(name, root / "src")
        conf = source / f"robossl_{name}" / "conf"
        (conf / "model" / "shared.yaml").write_text(f"name: {name}\n")
        shadowed = "# @package _global_\ndefaults:\n  - override /model: shared\n"
        (conf / "experiment" / name / "shadowed.yaml").write_text(shadowed)
        misnamed = f"{name}:\n  other:\n    name: {name}.mse\n"
        (conf / "evaluators" / f"{name}_misnamed.yaml").write_text(misnamed)
        pip_install_target(source, site)
    return site


def test_a_config_path_shipped_twice_is_reported_and_refused(colliding_site, tmp_path):
    listing = robossl(["plugins", "list"], tmp_path, colliding_site, COLUMNS="400")
    assert "config model/shared.yaml is shipped by robossl-alpha and robossl-beta" in listing.stdout
    assert "robossl-alpha: options not namespaced by the plugin" in listing.stdout
    assert "alpha_misnamed.yaml keys `alpha.other` but names the evaluator `alpha.mse`" in (
        listing.stdout
    )
    assert robossl(["plugins", "check"], tmp_path, colliding_site).returncode == 1
    # chosen on the command line: refused before Hydra runs
    chosen = robossl(["experiment=alpha/quick", "model=shared"], tmp_path, colliding_site)
    assert chosen.returncode == 2
    assert "shipped by robossl-alpha and robossl-beta" in chosen.stderr
    # chosen inside an experiment file: refused by the run before anything is built
    inside = robossl(["experiment=beta/shadowed"], tmp_path, colliding_site)
    assert inside.returncode != 0
    assert "shipped by robossl-alpha and robossl-beta" in inside.stderr
    assert not list(tmp_path.rglob("metrics.json"))


def test_compose_config_gives_the_cli_config_and_leaves_hydra_clear():
    from robossl.testing import compose_config

    cfg = compose_config("seed=7", "threads=1")
    assert cfg.seed == 7 and cfg.threads == 1
    assert "hydra" not in cfg and "hydra" in compose_config(hydra_config=True)
    assert not GlobalHydra.instance().is_initialized()
