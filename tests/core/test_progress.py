"""An evaluator's progress bar: every item passes through, and the bar names the evaluator,
its count and unit in the columns of training's bar."""

from __future__ import annotations

from types import SimpleNamespace

from robossl.evaluation import progress, track


def test_track_yields_every_item_and_draws_the_evaluators_bar(capsys):
    ctx = SimpleNamespace(key="pvp.placing")
    assert list(track(ctx, range(3), "episodes")) == [0, 1, 2]
    out = capsys.readouterr().out
    assert "eval/pvp.placing" in out and "3/3 episodes" in out


def test_progress_counts_what_the_loop_advances_and_pulses_without_a_total(capsys):
    ctx = SimpleNamespace(key="photobot.ransac")
    with progress(ctx, 6, "runs") as advance:
        for _ in range(3):
            advance(2)
    assert "6/6 runs" in capsys.readouterr().out
    assert list(track(ctx, iter("ab"), "pairs")) == ["a", "b"]  # no len: total unknown
    assert "2/-- pairs" in capsys.readouterr().out
