"""Shared fixtures of the GGIK tests: seeded generators and the robots of chapter 4."""

import pytest

from robossl_ggik.chunking import CACHE_ENV
from robossl_robots.testing import any_robot, generator, panda  # noqa: F401 (fixtures)


@pytest.fixture(autouse=True, scope="session")
def _chunk_calibrations_of_this_session(tmp_path_factory):
    """Keep the decoder-chunk calibrations of a test session apart from the user's file.

    Set in the environment, so CLI runs in subprocesses share the session's file.
    """
    path = tmp_path_factory.mktemp("chunks") / "ggik_chunks.json"
    mp = pytest.MonkeyPatch()
    mp.setenv(CACHE_ENV, str(path))
    yield path
    mp.undo()
