"""Claims: rules decide verdicts with their tests, records trace them to a run, docs follow."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest
from cli_runner import pip_install_target, robossl
from pydantic import TypeAdapter

from robossl.claims.declared import installed_claims, load_claims
from robossl.claims.records import finished_runs, record_runs
from robossl.claims.rules import Rule
from robossl.claims.table import expected_blocks, rows, stale_blocks, write_blocks
from robossl.errors import ConfigError

RULE = TypeAdapter(Rule)


def decide(rule: dict, *runs: dict[str, float]):
    return RULE.validate_python(rule).decide(list(runs))


# ------------------------------------------------------------------ rules on synthetic metrics
def test_value_rule_holds_within_its_tolerance_and_averages_runs():
    rule = {"test": "value", "metric": "m", "at_most": 10.0, "unit": "mm"}
    assert decide(rule, {"m": 9.0}).verdict == "holds"
    assert decide(rule, {"m": 11.0}).verdict == "does not hold"
    mixed = decide(rule, {"m": 8.0}, {"m": 13.0})  # mean 10.5
    assert mixed.verdict == "does not hold" and "mean of 2 runs" in mixed.ours
    assert decide(rule, {"other": 1.0}).verdict == "not measured"


@pytest.mark.parametrize(
    ("successes", "verdict"), [(20, "holds"), (12, "unresolved"), (3, "does not hold")]
)
def test_rate_rule_reads_the_binomial_interval(successes, verdict):
    rule = {"test": "rate", "counts": {"successes": "s", "trials": "n"}, "at_least": 0.5}
    outcome = decide(rule, {"s": successes, "n": 24})
    assert outcome.verdict == verdict
    assert f"{successes}/24" in outcome.ours and "Clopper-Pearson" in outcome.detail


def test_rate_rule_pools_the_runs_of_a_sweep():
    rule = {"test": "rate", "counts": {"successes": "s", "trials": "n"}, "at_least": 0.5}
    assert decide(rule, {"s": 7, "n": 8}, {"s": 7, "n": 8}).ours.startswith("14/16")


@pytest.mark.parametrize(
    ("a", "b", "verdict"),
    [(22, 4, "holds"), (12, 9, "unresolved"), (3, 20, "does not hold")],
)
def test_rate_difference_against_a_margin(a, b, verdict):
    rule = {
        "test": "rate_difference",
        "a": {"successes": "a_s", "trials": "n"},
        "b": {"successes": "b_s", "trials": "n"},
        "at_least": 0.2,
    }
    assert decide(rule, {"a_s": a, "b_s": b, "n": 24}).verdict == verdict


def _paired_metrics(deltas: list[float]) -> dict[str, float]:
    """``a`` = 10 + delta, ``b`` = 10 per setting; the two weightings of one evaluator."""
    metrics = {}
    for i, d in enumerate(deltas):
        metrics[f"eval/ssm.mpc/het/set{i}/cost"] = 10.0 + d
        metrics[f"eval/ssm.mpc/hom/set{i}/cost"] = 10.0
    return metrics


@pytest.mark.parametrize("method", ["sign", "wilcoxon"])
@pytest.mark.parametrize(
    ("deltas", "verdict"),
    [
        ([-1.0] * 10, "holds"),
        ([1.0] * 10, "does not hold"),
        ([-1.0, 1.0] * 5, "unresolved"),
    ],
)
def test_paired_rule_pairs_keys_by_their_wildcards(method, deltas, verdict):
    rule = {
        "test": "paired",
        "a": "eval/ssm.mpc/het/*/cost",
        "b": "eval/ssm.mpc/hom/*/cost",
        "expect": "less",
        "method": method,
    }
    outcome = decide(rule, _paired_metrics(deltas))
    assert outcome.verdict == verdict
    assert "of 10 pairs" in outcome.ours and "p = " in outcome.detail


def test_paired_rule_pairs_across_the_runs_of_a_sweep():
    rule = {"test": "paired", "a": "a", "b": "b", "expect": "greater", "method": "sign"}
    runs = [{"a": 2.0, "b": 1.0} for _ in range(6)]
    assert decide(rule, *runs).verdict == "holds"  # 6 of 6: one-sided p = 1/64
    assert decide(rule, *runs[:4]).verdict == "unresolved"  # 4 of 4: p = 1/16


def test_untested_claims_say_why():
    outcome = decide({"test": "untested", "reason": "needs a real robot"})
    assert outcome.verdict == "untested" and outcome.detail == "needs a real robot"


# ------------------------------------------------------------------ declared claims
def _claims_file(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "claims.yaml").write_text(textwrap.dedent(text))
    return folder


def test_a_claim_breaking_the_schema_is_one_error_naming_it(tmp_path):
    folder = _claims_file(
        tmp_path / "bad",
        """
        claims:
          - id: fine
            figure: Fig 1
            statement: s
            dissertation: d
            rule: {test: untested, reason: r}
          - id: no_command
            figure: Fig 2
            statement: s
            dissertation: d
            rule: {test: value, metric: m, at_least: 1}
        """,
    )
    with pytest.raises(ConfigError, match=r"claims\[1\] \(id 'no_command'\).*command"):
        load_claims(folder, "bad")
    folder = _claims_file(
        tmp_path / "kind",
        """
        claims:
          - {id: x, figure: f, statement: s, dissertation: d, command: robossl, rule: {test: vibes}}
        """,
    )
    with pytest.raises(ConfigError, match=r"id 'x'.*rule"):
        load_claims(folder, "kind")


def test_repeated_claim_ids_are_refused(tmp_path):
    item = (
        "  - {id: x, figure: f, statement: s, dissertation: d, rule: {test: untested, reason: r}}\n"
    )
    folder = _claims_file(tmp_path / "rep", "claims:\n" + item + item)
    with pytest.raises(ConfigError, match="repeat ids: x"):
        load_claims(folder, "rep")


# ------------------------------------------------------------------ records from a real run
@pytest.mark.slow
def test_a_real_run_is_recorded_traced_and_decided(run_in_process, tmp_path, plugin_site, capsys):
    run_dir = run_in_process("experiment=coretest/quick", "trainer.max_epochs=2")
    provenance = json.loads((run_dir / "provenance.json").read_text())
    assert provenance["cores"] >= 1 and provenance["wall_s"] > 0 and provenance["cpu_s"] > 0
    results = (run_dir / "results.md").read_text()
    claims_at = results.index("## Claims this run decides")
    assert "coretest.fits_toy_data" in results[claims_at:]
    assert claims_at < results.index("## coretest.mse")  # claims first, then each evaluator
    printed = capsys.readouterr().out  # the console summary: a line per decided claim
    summary = printed[printed.index("Claims this run decides") :]
    line = next(ln for ln in summary.splitlines() if "coretest.fits_toy_data" in ln)
    assert any(v in line for v in ("holds", "does not hold", "unresolved")), line
    assert "coretest.paper_size" not in summary  # untested: not decided by a run

    coretest = [p for p in installed_claims() if p.plugin == "coretest"]
    written = record_runs(finished_runs(run_dir), tuple(coretest))
    assert [claim.id for _, claim, _ in written] == ["fits_toy_data"]  # the other is untested
    record = json.loads(written[0][2].read_text())
    assert record["claim"] == "coretest.fits_toy_data"
    assert list(record["runs"][0]["metrics"]) == ["eval/coretest.mse/r2"]  # only what it reads
    assert record["runs"][0]["provenance"]["started"] == provenance["started"]

    table = {r.claim.id: r for r in rows(tuple(coretest))}
    assert table["fits_toy_data"].outcome.verdict in ("holds", "does not hold")
    assert "robossl" in table["fits_toy_data"].measured_by
    assert table["paper_size"].outcome.verdict == "untested"

    done = robossl(["claims", "--plugin", "coretest"], tmp_path, plugin_site, COLUMNS="300")
    assert done.returncode == 0, done.stderr
    assert "coretest.fits_toy_data" in done.stdout and "untested" in done.stdout
    missing = robossl(["claims", "record", str(tmp_path / "nothing")], tmp_path, plugin_site)
    assert missing.returncode == 2 and "does not exist" in missing.stderr


def test_recording_runs_that_measure_no_claim_says_what_each_reads(tmp_path):
    folder = _claims_file(
        tmp_path / "pkg" / "results",
        """
        claims:
          - {id: x, figure: f, statement: s, dissertation: d, command: robossl,
             rule: {test: value, metric: eval/a/b, at_least: 1}}
        """,
    )
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text(json.dumps({"eval/other": 1.0}))
    with pytest.raises(ConfigError, match="t.x reads eval/a/b"):
        record_runs(finished_runs(run), (load_claims(folder, "t"),))
    assert not (folder / "records").exists()


def test_a_claim_about_one_model_is_neither_decided_nor_recorded_by_a_baselines_run(tmp_path):
    folder = _claims_file(
        tmp_path / "pkg" / "results",
        """
        claims:
          - {id: x, figure: f, statement: s, dissertation: d, command: robossl,
             when: {model.name: t.policy, model.head: gmm},
             rule: {test: value, metric: eval/a/b, at_least: 1}}
        """,
    )
    claim = load_claims(folder, "t").claims[0]
    assert claim.applies_to({"model": {"name": "t.policy", "head": "gmm"}})
    assert not claim.applies_to({"model": {"name": "t.baseline"}})
    assert not claim.applies_to({})
    runs = {}
    for name in ("policy", "baseline"):
        run = runs[name] = tmp_path / name
        (run / ".hydra").mkdir(parents=True)
        (run / "metrics.json").write_text(json.dumps({"eval/a/b": 2.0}))
        model = {"name": f"t.{name}", "head": "gmm"}
        (run / ".hydra" / "config.yaml").write_text(json.dumps({"model": model}))
    with pytest.raises(ConfigError, match="from runs with model.name=t.policy model.head=gmm"):
        record_runs(finished_runs(runs["baseline"]), (load_claims(folder, "t"),))
    assert not (folder / "records").exists()
    written = record_runs(finished_runs(runs["policy"]), (load_claims(folder, "t"),))
    assert [c.id for _, c, _ in written] == ["x"]


# ------------------------------------------------------------------ generated docs
def test_doc_blocks_are_rewritten_from_the_registry_and_checked(tmp_path):
    folder = _claims_file(
        tmp_path / "site" / "pkg" / "results",
        """
        claims:
          - {id: x, figure: Fig 1, statement: s, dissertation: d,
             rule: {test: untested, reason: no robot}}
        """,
    )
    plugin = load_claims(folder, "t")
    doc = tmp_path / "plugins" / "t" / "docs" / "results.md"
    doc.parent.mkdir(parents=True)
    begin = "<!-- robossl claims {}: generated by `robossl claims --write`, do not edit -->"
    end = "<!-- end of robossl claims {} -->"
    doc.write_text(f"# t\n\n{begin.format('t')}\nold\n{end.format('t')}\n\nmore text\n")
    readme = tmp_path / "README.md"
    readme.write_text(f"counts:\n{begin.format('counts')}\n{end.format('counts')}\n")
    table = rows((plugin,))
    assert len(stale_blocks(table, tmp_path)) == 2
    assert set(write_blocks(table, tmp_path)) == {doc, readme}
    assert stale_blocks(table, tmp_path) == []
    assert "| t.x (Fig 1) | s | d | - (no robot) | **untested** | - |" in doc.read_text()
    assert (
        doc.read_text().endswith("more text\n")
        and "| t | 0 | 0 | 0 | 1 | 0 |" in readme.read_text()
    )


def test_a_plugin_installed_from_outside_the_checkout_is_not_counted_in_its_readme(tmp_path):
    """`make demo` installs the scaffolded example (with its claims) from build/demo: the
    repository's README counts only the plugins under plugins/, so its test holds after it."""
    here = load_claims(
        _claims_file(
            tmp_path / "site" / "here" / "results",
            "claims:\n  - {id: x, figure: f, statement: s, dissertation: d,"
            " rule: {test: untested, reason: r}}\n",
        ),
        "here",
    )
    elsewhere = load_claims(
        _claims_file(
            tmp_path / "site" / "elsewhere" / "results",
            "claims:\n  - {id: y, figure: f, statement: s, dissertation: d,"
            " rule: {test: untested, reason: r}}\n",
        ),
        "elsewhere",
    )
    (tmp_path / "plugins" / "here" / "docs").mkdir(parents=True)
    blocks = expected_blocks(rows((here, elsewhere)), tmp_path)
    counts = blocks[tmp_path / "README.md"]["counts"]
    assert "| here |" in counts and "elsewhere" not in counts


def test_the_repositorys_claims_tables_match_the_registry():
    """The README's counts and each chapter's table are what `robossl claims --write` makes."""
    assert stale_blocks(rows(installed_claims()), Path(__file__).resolve().parents[2]) == []


# ------------------------------------------------------------------ plugins check
BAD_CLAIMS = {
    "pyproject.toml": """
        [build-system]
        requires = ["setuptools>=69"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "robossl-badclaims"
        version = "0.0.1"

        [project.entry-points."robossl.claims"]
        badclaims = "robossl_badclaims"

        [tool.setuptools]
        packages = ["robossl_badclaims"]

        [tool.setuptools.package-data]
        robossl_badclaims = ["claims.yaml"]
    """,
    "robossl_badclaims/__init__.py": '"""Claims nobody can measure as declared."""\n',
    "robossl_badclaims/claims.yaml": """
        claims:
          - id: lost
            figure: Fig 9
            statement: A claim whose experiment nobody ships.
            dissertation: "1"
            command: robossl -m experiment=badclaims/missing seed=0,1,2
            rule: {test: value, metric: eval/x/y, at_least: 1}
          - id: elsewhere
            figure: Fig 9
            statement: A claim about a model its command does not train.
            dissertation: "1"
            command: robossl seed=0
            when: {model.name: badclaims.policy}
            rule: {test: value, metric: eval/x/y, at_least: 1}
    """,
}


@pytest.mark.slow
def test_a_claim_whose_command_does_not_compose_or_misses_its_when_fails_plugins_check(tmp_path):
    src = tmp_path / "src"
    for name, text in BAD_CLAIMS.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(textwrap.dedent(text).lstrip())
    site = tmp_path / "site"
    pip_install_target(src, site)
    done = robossl(["plugins", "check"], tmp_path, site, COLUMNS="1000")
    assert done.returncode == 1
    assert "claim badclaims.lost: its command" in done.stdout
    assert "does not compose" in done.stdout
    assert "claim badclaims.elsewhere: its command `robossl seed=0` runs without " in done.stdout
    assert "model.name=badclaims.policy (its `when`)" in done.stdout
