"""Discovery: listing from metadata, broken plugins isolated, duplicates, suggestions, kinds."""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import metadata

import pytest
from cli_runner import env_with, robossl

from robossl import registry
from robossl.errors import PluginLoadError, PluginNotFoundError, PluginValidationError
from robossl.listing import rows


def test_listing_reads_metadata_only(plugin_site, bad_site):
    code = (
        "import sys; from robossl.listing import rows; r = rows(); "
        "assert any(i['name'] == 'coretest.regressor' for i in r), r; "
        "heavy = [m for m in ('torch', 'lightning', 'robossl_coretest.models.regressor', 'hydra') "
        "if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env_with(plugin_site, bad_site),
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == "[]"


def test_json_listing_has_every_key_and_filters_by_kind(plugin_site, tmp_path):
    result = robossl(["plugins", "list", "--json", "--kind", "model"], tmp_path, plugin_site)
    assert result.returncode == 0, result.stderr
    items = json.loads(result.stdout)
    keys = {"kind", "name", "distribution", "version", "target", "summary", "status", "error"}
    assert all(set(i) == keys for i in items)
    assert {i["kind"] for i in items} == {"model"}
    mine = next(i for i in items if i["name"] == "coretest.regressor")
    assert mine["distribution"] == "robossl-coretest"
    assert mine["target"] == "robossl_coretest.models.regressor:CoretestModel"
    assert mine["summary"].startswith("MLP from 2 inputs")
    assert mine["status"] == "found"


def test_a_distribution_with_no_entry_points_is_listed_as_a_library(
    plugin_site, library_site, tmp_path
):
    result = robossl(
        ["plugins", "list", "--json", "--kind", "library"], tmp_path, plugin_site, library_site
    )
    assert result.returncode == 0, result.stderr
    items = json.loads(result.stdout)
    assert {i["kind"] for i in items} == {"library"}
    mine = [i for i in items if i["distribution"] == "robossl-corelib"]
    assert mine == [
        {
            "kind": "library",
            "name": "robossl_corelib",
            "distribution": "robossl-corelib",
            "version": "0.0.2",
            "target": "robossl_corelib",
            "summary": "Shared code for the core's tests: a library, no entry points.",
            "status": "found",
            "error": "",
        }
    ]
    # a plugin is not a library, nor is a distribution that needs robossl only for an extra
    others = {i["distribution"] for i in items}
    assert not others & {"robossl-coretest", "robossl-optional-user", "robossl"}
    table = robossl(
        ["plugins", "list", "--check"], tmp_path, plugin_site, library_site, COLUMNS="1000"
    )
    row = [ln for ln in table.stdout.splitlines() if "robossl-corelib" in ln]
    assert len(row) == 1 and row[0].startswith("library") and row[0].rstrip().endswith("ok")


def test_table_lists_broken_plugin_with_its_error_and_the_rest(plugin_site, bad_site, tmp_path):
    result = robossl(
        ["plugins", "list", "--check"], tmp_path, plugin_site, bad_site, COLUMNS="1000"
    )
    assert result.returncode == 1  # --check reports broken plugins through the exit status
    assert "No module named 'robossl_badplugins.missing_dependency'" in result.stdout
    good = [ln for ln in result.stdout.splitlines() if "coretest.mse" in ln]
    assert good and good[0].rstrip().endswith("ok")
    assert "Traceback" not in result.stdout + result.stderr


def test_duplicate_names_error_names_both_and_dist_prefix_picks(
    plugin_site, bad_site, in_process_sites
):
    in_process_sites(plugin_site, bad_site)
    with pytest.raises(PluginValidationError) as err:
        registry.find("model", "coretest.regressor")
    assert "robossl-coretest" in str(err.value) and "robossl-badplugins" in str(err.value)
    spec = registry.find("model", "robossl-coretest:coretest.regressor")
    assert spec.target == "robossl_coretest.models.regressor:CoretestModel"


def test_unknown_name_suggests_close_names(plugin_site, in_process_sites):
    in_process_sites(plugin_site)
    with pytest.raises(PluginNotFoundError) as err:
        registry.find("evaluator", "coretest.mes")
    assert "Did you mean 'coretest.mse'" in str(err.value)


def test_broken_import_and_wrong_kind_are_clear(bad_site, in_process_sites):
    in_process_sites(bad_site)
    with pytest.raises(PluginLoadError, match="robossl-badplugins.*missing_dependency"):
        registry.load("model", "bad.import")
    with pytest.raises(PluginValidationError, match="not a class whose instances are called"):
        registry.load("evaluator", "bad.kind")
    with pytest.raises(PluginValidationError, match="without a `needs = robossl.evaluation.Needs"):
        registry.load("evaluator", "bad.needs")
    status = {i["name"]: i["status"] for i in rows("model", check=True)}
    assert status["bad.import"] == "broken"


def test_unknown_kind_is_an_error():
    with pytest.raises(PluginNotFoundError, match="Kinds are: model, dataset"):
        registry.list_plugins("robot")


def test_plugin_commands_are_listed_and_dispatched(bad_site, tmp_path):
    help_text = robossl(["--help"], tmp_path, bad_site).stdout
    assert "echo" in help_text and "Print the arguments back" in help_text
    result = robossl(["echo", "a", "b"], tmp_path, bad_site)
    assert result.returncode == 3 and "echo: a b" in result.stdout


def test_listing_fits_the_terminal_and_marks_cut_cells(plugin_site, bad_site, tmp_path):
    result = robossl(["plugins", "list"], tmp_path, plugin_site, bad_site, COLUMNS="80")
    lines = result.stdout.splitlines()
    assert lines and all(len(line) <= 80 for line in lines)
    assert any("…" in line for line in lines)  # some summary was cut, visibly


def _spec(kind: str, name: str, distribution: str) -> registry.PluginSpec:
    group = registry.GROUPS[kind]
    entry_point = metadata.EntryPoint(name, "pkg.module:attr", group)
    return registry.PluginSpec(kind, name, distribution, "1", "pkg.module:attr", entry_point)


def test_plugin_names_are_namespaced_by_their_distribution():
    assert registry.naming_problem(_spec("simulator", "ssm.pendulum", "robossl-ssm")) is None
    assert registry.naming_problem(_spec("config", "ssm", "robossl-ssm")) is None
    assert registry.naming_problem(_spec("model", "my_lab.net", "robossl-My-Lab")) is None
    problem = registry.naming_problem(_spec("simulator", "pendulum", "robossl-ssm"))
    assert "'ssm.<name>'" in problem and "'ssm.pendulum'" in problem


def test_check_reports_a_plugin_named_outside_its_namespace(bad_site, tmp_path):
    result = robossl(["plugins", "check"], tmp_path, bad_site)
    assert result.returncode == 1
    assert "evaluator 'bad.kind' of robossl-badplugins" in " ".join(result.stdout.split())
