"""The house style's checks on real matplotlib figures: each flaw a reader meets is found,
and the helpers of robossl.figures remove it."""

from __future__ import annotations

from robossl import figures


def two_panels():
    fig, axes = figures.new_figure(1, 2)
    left, right = axes[0]
    left.plot([0, 1, 2], [1, 2, 3], label="ransac 5 px")
    left.plot([0, 1, 2], [1, 2, 3], label="ransac 10 px")
    left.set(xlabel="adjustment step", ylabel="keypoint error")
    right.plot([0, 0.5, 1], [1, 2, 3])
    right.set_xlabel("number of demos")
    return fig, left, right


def test_each_flaw_of_a_figure_is_named():
    fig, _, _ = two_panels()
    problems = "\n".join(figures.check_figure(fig))
    assert "'keypoint error' names a quantity but no unit" in problems
    assert "2 labelled artists but no legend" in problems
    assert "x ticks of 'adjustment step' are not integers" in problems
    assert "curve 'ransac 10 px' lies exactly on 'ransac 5 px'" in problems
    assert "axes 1: no y label" in problems
    assert "x ticks of 'number of demos' are not integers" in problems


def test_the_helpers_fix_what_the_checks_name():
    fig, left, right = two_panels()
    left.set_ylabel("keypoint error [px]")
    right.set_ylabel("success rate")
    figures.integer_axis(left, "x")
    figures.integer_axis(right, "x")
    assert figures.mark_identical(left) == [("ransac 10 px", "ransac 5 px")]
    figures.legend(left)
    assert figures.check_figure(fig) == []
    assert "(= ransac 5 px)" in left.get_legend().get_texts()[1].get_text()


def test_text_outside_a_small_figure_is_found_and_long_titles_wrap():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 1))
    ax = fig.subplots()
    ax.set(xlabel="a", ylabel="b", title="a title far too long for its panel " * 3)
    assert any("drawn outside the figure" in p for p in figures.check_figure(fig))
    fig, axes = figures.new_figure(1, 1)
    axes[0, 0].set(xlabel="a", ylabel="b")
    figures.fit_title(axes[0, 0], "a title far too long for its panel " * 3)
    assert figures.check_figure(fig) == []


def test_colours_do_not_repeat_for_many_lines():
    from matplotlib.colors import to_hex

    for n in (3, 11, 25):
        assert len({to_hex(c) for c in figures.colors(n)}) == n


def test_a_colourbar_needs_a_label():
    fig, axes = figures.new_figure(1, 1)
    ax = axes[0, 0]
    points = ax.scatter([0, 1], [0, 1], c=[0, 1])
    ax.set(xlabel="latent 1", ylabel="latent 2")
    bar = fig.colorbar(points, ax=ax)
    assert figures.check_figure(fig) == ["axes 1: a colourbar without a label"]
    bar.set_label("angle [rad]")
    assert figures.check_figure(fig) == []
