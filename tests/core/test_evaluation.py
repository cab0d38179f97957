"""The evaluator's toolkit, and the rules the core keeps for every evaluator of a run."""

from __future__ import annotations

import csv
import io
import logging

import matplotlib.pyplot as plt
import numpy as np
import pytest
import torch
from matplotlib.figure import Figure
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from torch.utils.tensorboard import SummaryWriter

from robossl.context import EvalContext
from robossl.errors import ConfigError
from robossl.evaluation import (
    Needs,
    RunParts,
    generator,
    model_state,
    rng,
    save_figure,
    write_table,
)
from robossl.needs import check_needs
from robossl.options import RunOptions
from robossl.runner import run_evaluators


def context(tmp_path, key="probe", seed=0, model=None, writer=None) -> EvalContext:
    return EvalContext(
        cfg=None,
        model=model,
        datamodule=None,
        simulator=None,
        trainer=None,
        output_dir=tmp_path,
        log=writer,
        seed=seed,
        key=key,
    )


def test_write_table_keeps_full_precision_in_csv_and_formats_markdown(tmp_path):
    rows = [{"robot": "panda", "err": 1.23456789}, {"robot": "kuka", "err": float("nan")}]
    write_table(rows, tmp_path, "errors", title="Errors (mm)", float_format=".2f")
    with open(tmp_path / "errors.csv") as handle:
        assert float(next(csv.DictReader(handle))["err"]) == 1.23456789
    md = (tmp_path / "errors.md").read_text()
    assert md.startswith("Errors (mm)\n") and "| panda | 1.23 |" in md and "| kuka | nan |" in md
    assert write_table([], tmp_path, "empty") is None and not (tmp_path / "empty.csv").exists()


def test_save_figure_logs_exactly_the_png_it_writes(tmp_path):
    writer = SummaryWriter(str(tmp_path / "tb"))
    fig = Figure(figsize=(3, 2))
    ax = fig.subplots()
    ax.plot([0, 1], [1, 0])
    ax.set(xlabel="a long x label that must not be clipped", ylabel="y")
    path = save_figure(context(tmp_path, writer=writer), fig, "curve")
    writer.close()
    events = EventAccumulator(str(tmp_path / "tb"), size_guidance={"images": 0})
    events.Reload()
    (logged,) = events.Images("eval/probe/curve")
    on_disk = plt.imread(path)[..., :3]
    shown = plt.imread(io.BytesIO(logged.encoded_image_string), format="png")[..., :3]
    assert shown.shape == on_disk.shape
    assert np.abs(shown - on_disk).max() <= 1 / 255 + 1e-6


def test_generators_follow_the_seed_and_the_key(tmp_path):
    def draw(**kw):
        return torch.rand(3, generator=generator(context(tmp_path, **kw)))

    assert torch.equal(draw(key="a"), draw(key="a"))
    assert not torch.equal(draw(key="a"), draw(key="b"))
    assert not torch.equal(draw(key="a"), draw(key="a", seed=1))
    ctx = context(tmp_path, key="a")
    assert rng(ctx, "x").random() != rng(ctx, "y").random()


def test_model_state_restores_the_mode_it_found(tmp_path):
    model = torch.nn.Linear(2, 2).eval()
    with model_state(model, train=True, device="cpu") as inner:
        assert inner.training
    assert not model.training


class NeedsLinear:
    """Declares a model of one class and a simulator."""

    needs = Needs(model=torch.nn.Linear, simulator=True)


def test_declared_needs_refuse_a_missing_part_or_a_model_of_another_class():
    linear = torch.nn.Linear(2, 2)
    check_needs("probe", NeedsLinear(), RunParts(model=linear, simulator=object()))
    with pytest.raises(ConfigError, match="evaluators.probe` .*needs a simulator"):
        check_needs("probe", NeedsLinear(), RunParts(model=linear))
    with pytest.raises(ConfigError, match="needs a trained model"):
        check_needs("probe", NeedsLinear(), RunParts(simulator=object()))
    with pytest.raises(ConfigError) as caught:
        check_needs("probe", NeedsLinear(), RunParts(model=torch.nn.ReLU(), simulator=object()))
    message = str(caught.value)
    assert "torch.nn.modules.linear.Linear" in message and "ReLU" in message


class GlobalDraw:
    """Uses the global generator, as careless evaluator code would."""

    def __call__(self, ctx):
        return {"draw": float(torch.rand(()))}


class LeavesTrainMode:
    """Forgets to restore the shared model."""

    def __call__(self, ctx):
        ctx.model.train()
        return {"training": float(ctx.model.training)}


class SeesMode:
    def __call__(self, ctx):
        return {"training": float(ctx.model.training)}


def test_evaluators_give_the_same_results_in_any_order(tmp_path, caplog):
    model = torch.nn.Linear(2, 2)
    writer = SummaryWriter(str(tmp_path / "tb"))
    args = dict(cfg=None, model=model, datamodule=None, simulator=None, trainer=None)
    options = RunOptions(seed=7)
    evaluators = [("first", GlobalDraw()), ("careless", LeavesTrainMode()), ("after", SeesMode())]
    with caplog.at_level(logging.WARNING):
        forward, _, _ = run_evaluators(evaluators, args, writer, tmp_path, options)
    backward, _, _ = run_evaluators(evaluators[::-1], args, writer, tmp_path, options)
    writer.close()
    assert forward == backward
    assert forward["eval/after/training"] == 0.0  # the core put the model back in eval mode
    assert "careless left it in train mode" in caplog.text
