"""The decoder chunk: an argument that is honoured, and a calibration measured once per machine.

Nothing here reads a clock's result: the tests count the decoder's real forward passes
(a forward hook) and read the calibration file, whatever times this machine measured.
"""

import json
import math
import os
import subprocess
import sys

import pytest
import torch

from robossl.build import build
from robossl.errors import ConfigError
from robossl_ggik import chunking
from robossl_ggik.evaluators.accuracy import Accuracy
from robossl_ggik.evaluators.timing import Timing
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import decoder_chunk, sample_configurations, sample_solutions
from robossl_ggik.solver import solve


@pytest.fixture
def model():
    torch.manual_seed(0)
    return GGIK(hidden=8, mlp_hidden=12, num_layers=1, latent_dim=4, num_components=2).eval()


@pytest.fixture
def calibrations(tmp_path, monkeypatch):
    """A calibration file of this test alone."""
    path = tmp_path / "chunks.json"
    monkeypatch.setenv(chunking.CACHE_ENV, str(path))
    return path


class DecoderPasses:
    """Counts the forward passes of a model's decoder (a real hook on the real module)."""

    def __init__(self, model: GGIK):
        self.count = 0
        model.decoder.register_forward_hook(self._seen)

    def _seen(self, *_):
        self.count += 1


PANDA_PAIRS = 18 * 18  # node pairs of one Panda graph


@pytest.mark.parametrize("chunk_edges, passes", [(1, 6), (2 * PANDA_PAIRS, 3), (1 << 30, 1)])
def test_chunk_edges_sets_the_graphs_per_decoder_pass(model, panda, generator, chunk_edges, passes):
    goals = panda.fk(panda.sample(2, generator))
    seen = DecoderPasses(model)
    q = sample_configurations(model, panda, goals, 3, generator, chunk_edges=chunk_edges)
    assert q.shape == (2, 3, 7)
    assert seen.count == passes  # 6 graphs, at least one per pass


def test_solve_and_sample_solutions_pass_chunk_edges_on(model, panda, generator, calibrations):
    goals = panda.fk(panda.sample(2, generator))
    seen = DecoderPasses(model)
    solve(panda, goals, 4, 2, model=model, generator=generator, chunk_edges=PANDA_PAIRS)
    assert seen.count == 8
    sample_solutions(model, panda, goals, 4, 2, generator, chunk_edges=4 * PANDA_PAIRS)
    assert seen.count == 8 + 2
    assert not calibrations.exists()  # a chunk given is a chunk used: nothing measured


@pytest.mark.parametrize("bad", [0, -3, 2.5])
def test_a_bad_chunk_is_named(model, panda, generator, bad):
    goals = panda.fk(panda.sample(1, generator))
    for call in (
        lambda: solve(panda, goals, 2, 1, model=model, chunk_edges=bad),
        lambda: sample_solutions(model, panda, goals, 2, 1, chunk_edges=bad),
        lambda: sample_configurations(model, panda, goals, 2, chunk_edges=bad),
    ):
        with pytest.raises(ConfigError, match="chunk_edges"):
            call()


def test_evaluators_take_chunk_edges_as_a_checked_config_key():
    names = ("accuracy", "generalization", "multimodality", "refinement", "joint_limits", "timing")
    for name in names:
        with pytest.raises(ConfigError, match="chunk_edges"):
            build("evaluator", {"name": f"ggik.{name}", "chunk_edges": 0}, name, {"seed": 0})
    assert Accuracy(chunk_edges=512).chunk_edges == 512
    assert Timing(chunk_edges=None).chunk_edges is None


def test_calibration_is_measured_once_then_read_back(model, panda, generator, calibrations):
    goals = panda.fk(panda.sample(2, generator))
    seen = DecoderPasses(model)
    first = sample_configurations(model, panda, goals, 3, torch.Generator().manual_seed(5))
    entries = json.loads(calibrations.read_text())["entries"]
    key = chunking.machine_key(12, torch.float32)  # the MLP width, float32
    assert list(entries) == [key]
    chosen = entries[key]["chunk_edges"]
    times = entries[key]["seconds_per_graph"]
    assert sorted(int(k) for k in times) == sorted(chunking.CANDIDATES)
    assert times[str(chosen)] == min(times.values())  # the fastest of the sweep
    measured = seen.count
    assert measured > math.ceil(6 / max(1, chosen // PANDA_PAIRS))  # calibration passes ran

    written = calibrations.read_bytes()
    seen.count = 0
    again = sample_configurations(model, panda, goals, 3, torch.Generator().manual_seed(5))
    assert seen.count == math.ceil(6 / max(1, chosen // PANDA_PAIRS))  # no calibration passes
    assert calibrations.read_bytes() == written
    torch.testing.assert_close(first, again)  # the calibration drew none of the samples


def test_a_stored_chunk_is_used_as_stored(model, panda, generator, calibrations):
    key = chunking.machine_key(12, torch.float32)
    entry = {"chunk_edges": 1, "seconds_per_graph": {}, "measured_at": "by hand"}
    calibrations.write_text(json.dumps({"format": 1, "entries": {key: entry}}))
    written = calibrations.read_bytes()
    seen = DecoderPasses(model)
    sample_configurations(model, panda, panda.fk(panda.sample(2, generator)), 3)
    assert seen.count == 6  # one graph per pass: the stored chunk, not a fresh measurement
    assert calibrations.read_bytes() == written
    assert decoder_chunk(model, panda) == 1
    assert decoder_chunk(model, panda, 4096) == 4096


def test_another_width_adds_its_entry_and_a_damaged_file_is_measured_anew(
    model, panda, generator, calibrations
):
    calibrations.write_text("{ not json")
    goals = panda.fk(panda.sample(1, generator))
    sample_configurations(model, panda, goals, 2)
    wide = GGIK(hidden=8, mlp_hidden=20, num_layers=1, latent_dim=4, num_components=2).eval()
    sample_configurations(wide, panda, goals, 2)
    entries = json.loads(calibrations.read_text())["entries"]
    assert sorted(entries) == sorted(chunking.machine_key(w, torch.float32) for w in (12, 20))


def test_another_process_reads_the_stored_chunk(model, panda, calibrations, tmp_path):
    ckpt = tmp_path / "model.pt"
    torch.save(model, ckpt)
    script = (
        "import torch, sys; from robossl_ggik.solver import solve;"
        "from robossl_robots import robots;"
        "m = torch.load(sys.argv[1], weights_only=False); p = robots.get('panda');"
        "solve(p, p.fk(p.sample(1)), 2, 1, model=m)"
    )
    env = {**os.environ, chunking.CACHE_ENV: str(calibrations), "OMP_NUM_THREADS": "1"}
    run = lambda: subprocess.run(  # noqa: E731
        [sys.executable, "-c", script, str(ckpt)], env=env, check=True, capture_output=True
    )
    run()
    written = calibrations.read_bytes()
    assert len(json.loads(written)["entries"]) == 1
    run()
    assert calibrations.read_bytes() == written  # read back, not measured again


def test_an_unwritable_cache_measures_once_per_process(
    model, panda, generator, tmp_path, monkeypatch
):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(chunking.CACHE_ENV, str(blocker / "chunks.json"))
    goals = panda.fk(panda.sample(1, generator))
    seen = DecoderPasses(model)
    sample_configurations(model, panda, goals, 2)
    first = seen.count
    seen.count = 0
    sample_configurations(model, panda, goals, 2)
    assert seen.count < first  # no second calibration, though nothing could be written
    assert blocker.read_text() == "not a folder"
