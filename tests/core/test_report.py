"""``robossl report`` on run dirs written by hand the way Hydra and the runner write them."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import robossl
from robossl.errors import ConfigError
from robossl.report import Stat, build_table, format_stat, main


def make_run(run: Path, overrides: list[str], metrics: dict | None) -> Path:
    """A run dir: ``.hydra/overrides.yaml`` always, ``metrics.json`` unless the run failed."""
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    (run / ".hydra" / "config.yaml").write_text("seed: 0\n")
    if metrics is not None:
        (run / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return run


def make_sweep(root: Path) -> Path:
    """Two settings x three seeds; the last seed of ``false`` failed before writing metrics."""
    job = 0
    for het, base in (("true", 1.0), ("false", 4.0)):
        for seed in range(3):
            metrics = {
                "eval/ssm.prediction/se": base + seed,  # true: 1, 2, 3; false: 4, 5
                "eval/ssm.prediction/ssim": 0.9 - 0.1 * base,
                "val/loss": -10.0 * base,
            }
            failed = het == "false" and seed == 2
            overrides = ["experiment=ssm/pendulum", f"model.heteroscedastic={het}", f"seed={seed}"]
            make_run(root / str(job), overrides, None if failed else metrics)
            (root / str(job) / "prediction").mkdir()
            (root / str(job) / "prediction" / "by_horizon.csv").write_text("h,se\n1,0.1\n")
            job += 1
    (root / "multirun.yaml").write_text("hydra: {}\n")
    return root


def snapshot(root: Path) -> dict[str, tuple[int, str]]:
    return {
        str(p.relative_to(root)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
        for p in root.rglob("*")
        if p.is_file()
    }


def test_rows_are_mean_and_std_over_seeds(tmp_path: Path) -> None:
    table = build_table([make_sweep(tmp_path / "sweep")])
    assert table.columns == ["model.heteroscedastic"]
    assert table.constant == {"experiment": "ssm/pendulum"}
    by_het = {row.overrides["model.heteroscedastic"]: row for row in table.rows}
    se_true = by_het["true"].stats["eval/ssm.prediction/se"]
    assert (se_true.mean, se_true.std, se_true.n) == (2.0, 1.0, 3)
    se_false = by_het["false"].stats["eval/ssm.prediction/se"]
    assert se_false.mean == 4.5 and se_false.std == pytest.approx(math.sqrt(0.5))
    assert by_het["false"].n == 2
    assert "seed" not in by_het["true"].overrides
    assert [p.name for p in by_het["true"].runs] == ["0", "1", "2"]
    assert table.skipped == {tmp_path / "sweep" / "5": "no metrics.json (failed or unfinished)"}
    assert table.metrics == ["eval/ssm.prediction/se", "eval/ssm.prediction/ssim", "val/loss"]


def test_markdown_shows_varying_columns_constants_n_and_failures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = make_sweep(tmp_path / "sweep")
    assert main([str(sweep)]) == 0
    out = capsys.readouterr().out
    assert "Constant: experiment=ssm/pendulum" in out
    assert "Skipped 1 run(s), no metrics.json" in out and str(sweep / "5") in out
    lines = [line for line in out.splitlines() if line.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header == ["model.heteroscedastic", "n", *build_table([sweep]).metrics]
    rule = [c.strip() for c in lines[1].strip("|").split("|")]
    assert set(rule[0]) == {"-"} and all(c.endswith(":") and set(c[:-1]) == {"-"} for c in rule[1:])
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]
    assert cells[0][:3] == ["true", "3", "2.0 ± 1.0"]  # sorted by the first metric, ascending
    assert cells[1][:3] == ["false", "2", "4.50 ± 0.71"]
    assert "experiment" not in lines[0]  # constant overrides are not columns


def test_csv_format(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sweep = make_sweep(tmp_path / "sweep")
    assert main([str(sweep), "--format", "csv", "--metric", "eval/ssm.prediction/se"]) == 0
    captured = capsys.readouterr()
    rows = list(csv.DictReader(io.StringIO(captured.out)))
    assert list(rows[0]) == [
        "model.heteroscedastic",
        "n",
        "eval/ssm.prediction/se mean",
        "eval/ssm.prediction/se std",
        "eval/ssm.prediction/se n",
    ]
    assert rows[0]["model.heteroscedastic"] == "true"
    assert float(rows[0]["eval/ssm.prediction/se mean"]) == 2.0
    assert float(rows[0]["eval/ssm.prediction/se std"]) == 1.0
    assert rows[1]["n"] == "2" and float(rows[1]["eval/ssm.prediction/se mean"]) == 4.5
    assert "Skipped 1 run(s)" in captured.err  # notes go to stderr so stdout stays CSV


def test_sweep_discovery_is_recursive_and_natural_ordered(tmp_path: Path) -> None:
    root = tmp_path / "multirun" / "2026-01-01" / "12-00-00"
    for job in range(12):
        make_run(root / str(job), [f"model.lr={job}", "seed=0"], {"val/loss": float(job)})
    (root / "3" / "accuracy").mkdir()
    (root / "3" / "accuracy" / "metrics.json").write_text('{"val/loss": 99.0}')  # not a run
    table = build_table([tmp_path / "multirun"], sort="model.lr")
    assert [row.overrides["model.lr"] for row in table.rows] == [str(j) for j in range(12)]
    assert all(row.n == 1 for row in table.rows)
    assert sum(row.n for row in table.rows) == 12


def test_run_dirs_and_several_dirs(tmp_path: Path) -> None:
    a = make_run(tmp_path / "runs" / "a", ["model.lr=0.01", "seed=0"], {"val/loss": 1.0})
    b = make_run(tmp_path / "runs" / "b", ["model.lr=0.01", "seed=1"], {"val/loss": 3.0})
    sweep = make_sweep(tmp_path / "sweep")
    single = build_table([a])
    assert len(single.rows) == 1 and single.rows[0].n == 1 and single.columns == []
    assert single.constant == {"model.lr": "0.01"}
    both = build_table([a, b, a])  # a given twice counts once
    assert both.rows[0].n == 2 and both.rows[0].stats["val/loss"].mean == 2.0
    mixed = build_table([tmp_path / "runs", sweep])
    assert mixed.columns == ["model.lr", "experiment", "model.heteroscedastic"]
    assert sum(row.n for row in mixed.rows) == 7


def test_report_writes_nothing_into_the_run_dirs(tmp_path: Path) -> None:
    sweep = make_sweep(tmp_path / "sweep")
    before = snapshot(tmp_path)
    assert main([str(sweep)]) == 0
    assert main([str(sweep), "--format", "csv", "--metric", "eval/*", "--sort", "val/loss"]) == 0
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep"]


def test_metric_selection_by_glob_prefix_and_comma(tmp_path: Path) -> None:
    sweep = make_sweep(tmp_path / "sweep")
    assert build_table([sweep], ["eval/*/ssim"]).metrics == ["eval/ssm.prediction/ssim"]
    assert build_table([sweep], ["eval/ssm.prediction"]).metrics == [
        "eval/ssm.prediction/se",
        "eval/ssm.prediction/ssim",
    ]
    assert build_table([sweep], ["val/loss", "eval/*"]).metrics == [
        "val/loss",
        "eval/ssm.prediction/se",
        "eval/ssm.prediction/ssim",
    ]


def test_unknown_metric_or_sort_key_fails_with_suggestions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = make_sweep(tmp_path / "sweep")
    assert main([str(sweep), "--metric", "eval/ssm.prediction/ssm"]) == 2
    err = capsys.readouterr().err
    assert "did you mean eval/ssm.prediction/ssim" in err and "Traceback" not in err
    with pytest.raises(ConfigError, match="neither a metric nor an override key"):
        build_table([sweep], sort="model.lr")


def test_sorting_by_metric_override_and_descending(tmp_path: Path) -> None:
    for job, (lr, loss) in enumerate([("1e-2", 0.5), ("3e-4", 0.2), ("1e-3", 0.9)]):
        make_run(tmp_path / str(job), [f"model.lr={lr}"], {"val/loss": loss, "eval/x/acc": -loss})
    lrs = lambda table: [row.overrides["model.lr"] for row in table.rows]  # noqa: E731
    assert lrs(build_table([tmp_path])) == ["1e-3", "1e-2", "3e-4"]  # first metric: eval/x/acc
    assert lrs(build_table([tmp_path], sort="val/loss")) == ["3e-4", "1e-2", "1e-3"]
    assert lrs(build_table([tmp_path], sort="val/loss", descending=True)) == [
        "1e-3",
        "1e-2",
        "3e-4",
    ]
    assert lrs(build_table([tmp_path], sort="model.lr")) == ["3e-4", "1e-3", "1e-2"]


def test_missing_metric_nan_and_resumed_runs(tmp_path: Path, capsys) -> None:
    make_run(tmp_path / "0", ["model.k=1", "seed=0"], {"val/loss": 1.0, "eval/acc/top1": 0.5})
    resumed = ["model.k=1", "seed=1", "ckpt=last", f"hydra.run.dir={tmp_path / '1'}"]
    make_run(tmp_path / "1", resumed, {"val/loss": 2.0})  # as `robossl resume` reruns it
    make_run(tmp_path / "2", ["model.k=2", "seed=0"], {"val/loss": None, "eval/acc/top1": 0.7})
    table = build_table([tmp_path], sort="val/loss")
    first, second = table.rows
    assert first.overrides == {"model.k": "1"} and first.n == 2
    assert first.stats["eval/acc/top1"].n == 1
    assert math.isnan(second.stats["val/loss"].mean)  # the runner writes NaN as null
    assert main([str(tmp_path), "--metric", "eval/acc/top1"]) == 0
    out = capsys.readouterr().out
    assert "0.5000 (n=1)" in out and "0.7000" in out


@pytest.mark.parametrize(
    ("stat", "text"),
    [
        (Stat(2.0, 1.0, 3), "2.0 ± 1.0"),
        (Stat(0.98765, 0.00123, 3), "0.9877 ± 0.0012"),
        (Stat(12345.6, 678.9, 3), "12346 ± 679"),
        (Stat(0.25, 0.0, 2), "0.2500 ± 0"),
        (Stat(0.123456, None, 1), "0.1235"),
        (Stat(math.nan, math.nan, 2), "nan ± nan"),
    ],
)
def test_number_format(stat: Stat, text: str) -> None:
    assert format_stat(stat) == text


def test_bad_dirs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "missing")]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no run dirs under"):
        build_table([tmp_path / "empty"])
    make_run(tmp_path / "failed" / "0", ["seed=0"], None)
    assert main([str(tmp_path / "failed")]) == 1
    assert "no run has a metrics.json" in capsys.readouterr().err


def test_module_runs_without_importing_torch(tmp_path: Path) -> None:
    sweep = make_sweep(tmp_path / "sweep")
    code = (
        "import sys, robossl.report as r; rc = r.main(sys.argv[1:]); "
        "assert 'torch' not in sys.modules, 'report imported torch'; sys.exit(rc)"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(robossl.__file__).parents[1])}
    done = subprocess.run(
        [sys.executable, "-c", code, str(sweep), "--format", "md"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "| true" in done.stdout


def test_without_metric_the_table_holds_the_headline_metrics_and_counts_grammatically(
    tmp_path: Path, capsys
) -> None:
    run = make_run(
        tmp_path / "run",
        ["experiment=ssm/quick"],
        {
            "eval/ssm.prediction/clean/psnr": 20.0,
            "eval/ssm.prediction/clean/se": 3.0,
            "eval/ssm.prediction/noise/se": 4.0,
            "val/loss": -1.0,
        },
    )
    (run / "headline.json").write_text(json.dumps(["eval/ssm.prediction/clean/psnr"]))
    table = build_table([run])
    assert table.metrics == ["val/loss", "eval/ssm.prediction/clean/psnr"]
    assert main([str(run)]) == 0
    out = capsys.readouterr().out
    assert "1 run in 1 row;" in out and "1 runs" not in out
    assert "eval/ssm.prediction/noise/se" not in out
    # runs that recorded no headline keep every metric as columns
    (run / "headline.json").unlink()
    assert "eval/ssm.prediction/noise/se" in build_table([run]).metrics
