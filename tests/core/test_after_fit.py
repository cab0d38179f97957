"""The after-fit hook: each kept checkpoint gets the measurement of its own weights, saved by
the core; files with the same weights are measured once; the model ends on the final file."""

from __future__ import annotations

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader, TensorDataset

from robossl.after_fit import MeasuresAfterFit, measure_after_fit
from robossl.checkpoints import BestCheckpoint, LatestCheckpoint, checksum_path, read_checkpoint


class Regressor(L.LightningModule):
    """A linear model whose after-fit hook measures its mean squared error on the training set."""

    def __init__(self):
        super().__init__()
        self.linear = torch.nn.Linear(3, 1)
        self.register_buffer("train_error", torch.tensor(float("nan")))
        self.measured = 0

    def _loss(self, batch):
        x, y = batch
        return torch.nn.functional.mse_loss(self.linear(x), y)

    def training_step(self, batch, batch_idx):
        return self._loss(batch)

    def validation_step(self, batch, batch_idx):
        self.log("val/loss", self._loss(batch))

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.1)

    def after_fit(self, datamodule) -> None:
        self.measured += 1
        with torch.no_grad():
            self.train_error.fill_(float(self._loss(datamodule.dataset.tensors)))


class Data(L.LightningDataModule):
    def __init__(self):
        super().__init__()
        g = torch.Generator().manual_seed(0)
        x = torch.randn(64, 3, generator=g)
        self.dataset = TensorDataset(x, x @ torch.tensor([[1.0], [-2.0], [0.5]]))

    def train_dataloader(self):
        return DataLoader(self.dataset, batch_size=16)

    def val_dataloader(self):
        return DataLoader(self.dataset, batch_size=64)


def _error_of(path, data) -> float:
    model = Regressor()
    model.load_state_dict(read_checkpoint(path)["state_dict"])
    return float(model._loss(data.dataset.tensors))


@pytest.fixture
def trained(tmp_path):
    """A 3-epoch fit whose best.ckpt (mode max: the first epoch) differs from last.ckpt."""
    torch.manual_seed(0)
    model, data = Regressor(), Data()
    best = BestCheckpoint(tmp_path, monitor="val/loss", mode="max")
    latest = LatestCheckpoint(tmp_path)
    L.Trainer(
        max_epochs=3,
        accelerator="cpu",
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[best, latest],
    ).fit(model, datamodule=data)
    return model, data, tmp_path / "best.ckpt", latest.path


def test_each_checkpoint_holds_the_measurement_of_its_own_weights(trained):
    model, data, best, last = trained
    assert isinstance(model, MeasuresAfterFit)
    measure_after_fit(model, data, [best, last], best, write=True)
    values = {p: float(read_checkpoint(p)["state_dict"]["train_error"]) for p in (best, last)}
    for path, value in values.items():
        assert value == pytest.approx(_error_of(path, data), rel=1e-6)
    assert values[best] != pytest.approx(values[last])  # two weights, two measurements
    assert float(model.train_error) == pytest.approx(values[best])  # ends on the final file
    assert torch.equal(model.linear.weight, read_checkpoint(best)["state_dict"]["linear.weight"])
    resumed = read_checkpoint(last)
    assert resumed["epoch"] == 2 and resumed["optimizer_states"]  # still resumable


def test_same_weights_are_measured_once_and_other_ranks_write_nothing(trained, tmp_path):
    model, data, best, _ = trained
    copy = tmp_path / "copy.ckpt"
    copy.write_bytes(best.read_bytes())
    checksum_path(copy).write_text(checksum_path(best).read_text().replace("best", "copy"))
    before = copy.read_bytes()
    measure_after_fit(model, data, [best, copy], best, write=False)
    assert model.measured == 1 and copy.read_bytes() == before
    assert torch.isnan(read_checkpoint(best)["state_dict"]["train_error"])
