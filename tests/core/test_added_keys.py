"""Keys a command line adds with ``+`` are refused like misspelt ones, through the real CLI."""

from __future__ import annotations

import pytest
from cli_runner import robossl

TINY = ["experiment=coretest/quick", "trainer.max_epochs=1", "dataset.num_samples=200"]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("override", "suggestion"),
    [
        ("+seeed=3", "Did you mean `seed`?"),
        ("++fitt=false", "Did you mean `fit`?"),
        ("+evaluators.acuracy.num_problems=20", "Did you mean `evaluators.ggik.accuracy`?"),
    ],
)
def test_unknown_keys_added_with_plus_are_refused(override, suggestion, plugin_site, tmp_path):
    result = robossl([*TINY, override], tmp_path, plugin_site)
    assert result.returncode != 0 and "Traceback" not in result.stderr, result.stderr[-3000:]
    (line,) = [line for line in result.stderr.splitlines() if "robossl" in line]
    assert f"(added by `{override}`)" in line and suggestion in line
    assert not list(tmp_path.rglob("metrics.json")) and not list(tmp_path.rglob("*.ckpt"))
