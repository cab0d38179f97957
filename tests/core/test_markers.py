"""The ``slow`` marker follows what a test does (the root ``conftest.py``): these helpers
stand for tests and are classified the way the collection hook classifies them."""

from __future__ import annotations

import importlib.util
import multiprocessing
import subprocess
import sys
from pathlib import Path

import lightning as L
import pytest
import torch
from cli_runner import robossl

from robossl import runner
from robossl.registry import find

ROOT_CONFTEST = Path(__file__).resolve().parents[2] / "conftest.py"


@pytest.fixture(scope="module")
def classify():
    spec = importlib.util.spec_from_file_location("robossl_suite_conftest", ROOT_CONFTEST)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.starts_a_process_runs_or_trains


def _cli(tmp_path):
    return robossl(["plugins", "list"], tmp_path)


def _through_a_helper(tmp_path):
    return _cli(tmp_path).returncode


def _fresh_interpreter():
    return subprocess.run([sys.executable, "-c", "pass"], check=True)


def _spawned_worker():
    return multiprocessing.get_context("spawn").Process(target=print)


def _whole_run(cfg):
    return runner.run(cfg)


def _fits(model, data):
    L.Trainer(max_epochs=1).fit(model, data)


def _tensor_maths():
    return torch.zeros(3).sum()


def _registry_lookup():
    return find("models", "coretest")


def _uses_lightning_without_fitting(model):
    return isinstance(model, L.LightningModule)


@pytest.mark.parametrize(
    "helper",
    [_cli, _through_a_helper, _fresh_interpreter, _spawned_worker, _whole_run, _fits],
)
def test_processes_whole_runs_and_training_are_slow(classify, helper):
    assert classify(helper)


@pytest.mark.parametrize(
    "helper", [_tensor_maths, _registry_lookup, _uses_lightning_without_fitting]
)
def test_tests_that_do_none_of_that_are_not(classify, helper):
    assert not classify(helper)


#: Looked up at run time, so that this module's own tests stay fast (naming a helper that
#: starts the CLI would make the test that names it slow, as it should).
FIXTURES = {"starts the CLI": _through_a_helper}


def test_a_fixture_that_starts_the_cli_makes_its_test_slow(classify):
    assert classify(_tensor_maths, FIXTURES["starts the CLI"])
