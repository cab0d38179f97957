"""Plausible mistakes of a new user, through the real CLI: each is one paragraph of the
project's own (no Hydra advice, no traceback, no import-time INFO lines) and leaves no run
dir and no TensorBoard run behind.

The chapter plugins are the installed ones; the monitor typo trains the core's test plugin,
since it can only be seen once the model has logged its metrics.
"""

from __future__ import annotations

import pytest
from cli_runner import robossl

#: lines a config error must not print: Hydra's advice, and notes logged while importing
NOISE = (
    "HYDRA_FULL_ERROR",
    "To append to your config",
    "Traceback",
    "OpenGL_accelerate",
    "MUJOCO_GL=",
    "MuJoCo library version",
    "Error executing job",
)


def assert_one_paragraph(result, *expected: str) -> str:
    """The run failed with status 2 and one ``robossl: error:`` paragraph naming ``expected``."""
    assert result.returncode == 2, result.stderr[-2000:]
    errors = [line for line in result.stderr.splitlines() if line.startswith("robossl: error:")]
    assert len(errors) == 1, result.stderr[-2000:]
    for text in expected:
        assert text in errors[0], errors[0]
    output = result.stdout + result.stderr
    for noise in NOISE:
        assert noise not in output, f"{noise!r} printed:\n{output[-2000:]}"
    return errors[0]


def assert_nothing_left(cwd) -> None:
    """No run dir (and so no TensorBoard run) under the default output folder."""
    outputs = cwd / "outputs"
    left = sorted(p for p in outputs.rglob("*")) if outputs.exists() else []
    assert not left, f"left behind: {left[:5]}"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["experiment=ssm/quick", "trainer.max_epoch=5"], ["Did you mean `trainer.max_epochs`"]),
        (
            ["experiment=pvp/quick", "evaluators.pvp.placing.num_rolouts=4"],
            ["Did you mean `evaluators.pvp.placing.num_rollouts`"],
        ),
        (
            ["experiment=photobot/quick", "evaluators.photobot.ransac.stpes=4"],
            ["Did you mean `evaluators.photobot.ransac.steps`"],
        ),
        (
            ["experiment=ggik/quick", "simulator.image_size=-5"],
            ["`experiment=ggik/quick` selects no simulator", "`simulator=<option>`"],
        ),
        (["experiment=example/quick"], ["example plugin is not installed", "make demo"]),
        (
            ["experiment=ssm/quick", "trainer.gradient_clip_val=1"],
            ["`+trainer.gradient_clip_val=1`"],
        ),
    ],
    ids=["nested-typo", "evaluator-typo", "photobot-typo", "no-simulator", "example", "addable"],
)
def test_a_key_hydra_cannot_override_is_answered_by_the_project(tmp_path, args, expected):
    result = robossl(args, tmp_path, timeout=600)
    assert_one_paragraph(result, *expected)
    assert_nothing_left(tmp_path)


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["experiment=pvp/quick", "dataset.batch_size=0"], ["`dataset.batch_size=0` is invalid"]),
        (
            ["experiment=pvp/quick", "evaluators.pvp.placing.num_rollouts=0"],
            ["`evaluators.pvp.placing.num_rollouts=0` is invalid"],
        ),
        (
            ["experiment=photobot/quick", "evaluators.photobot.suggestion.num_images=2"],
            ["`num_images=2`", "evaluators.photobot.suggestion"],
        ),
    ],
    ids=["pvp-dataset", "pvp-evaluator", "suggestion-gallery"],
)
def test_a_bad_value_of_a_chapter_is_refused_before_anything_is_built(tmp_path, args, expected):
    result = robossl(args, tmp_path, timeout=600)
    assert_one_paragraph(result, *expected)
    assert "GPU available" not in result.stdout + result.stderr  # before the Trainer is made
    assert_nothing_left(tmp_path)


def test_a_misspelt_monitor_leaves_no_run_and_no_tensorboard_run(plugin_site, tmp_path):
    args = ["experiment=coretest/quick", "dataset.num_samples=600", "monitor=val/los"]
    result = robossl(args, tmp_path, plugin_site)
    assert_one_paragraph(result, "`monitor=val/los` is not a metric", "`monitor=val/loss`")
    assert_nothing_left(tmp_path)


def test_dino_weights_that_are_no_state_dict_name_the_real_key(tmp_path):
    weights = tmp_path / "weights.pth"
    weights.write_text("101")
    args = [
        "experiment=photobot/quick",
        "evaluators=[photobot_correspondences]",
        "evaluators.photobot.correspondences.matchers=[dino]",
        f"evaluators.photobot.correspondences.dino_weights={weights}",
    ]
    result = robossl(args, tmp_path, timeout=600)
    output = result.stdout + result.stderr
    assert result.returncode != 0
    assert f"`dino_weights={weights}`: the file is not a state dict" in output
    assert "study.dino_weights" in output and "photobot.dino_weights" not in output
    assert "(101)" not in output and "Traceback" not in output


def test_solve_with_a_string_goal_says_what_goals_are():
    from robossl.errors import ConfigError
    from robossl_ggik import solve
    from robossl_robots import robots

    with pytest.raises(ConfigError, match=r"goals must be end-effector poses: a \(G, 4, 4\)"):
        solve(robots.get("panda"), "goal")
