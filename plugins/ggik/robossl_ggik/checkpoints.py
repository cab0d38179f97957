"""GGIK checkpoints: the shipped models (package data) and the small shipped file format.

The shipped models live in ``robossl_ggik/weights/<name>.ckpt`` inside the installed package
and are found with :mod:`importlib.resources`, so they work from a wheel as well as from
a checkout. A shipped file holds only ``hyper_parameters`` and ``state_dict`` (no optimizer
state): small, and loadable with ``torch.load(weights_only=True)``. Lightning checkpoints of
a run have the same two keys, so :func:`load_model` reads both. Both are written and read
through the core (:func:`robossl.checkpoints.write_checkpoint` / ``read_checkpoint``), so
each has its ``<name>.ckpt.sha256`` beside it (shipped in the package too) and a damaged
file is refused, never loaded.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, get_args

import torch

from robossl.errors import ConfigError

if TYPE_CHECKING:
    from robossl_ggik.model import GGIK

#: The shipped models: one for the Panda, one for the five commercial robots together.
Shipped = Literal["panda", "multi_robot"]
SHIPPED: tuple[str, ...] = get_args(Shipped)
MULTI_ROBOT = "multi_robot"
_MODELS: dict[tuple[str, float], GGIK] = {}


def shipped_path(name: str) -> Path:
    """The file of shipped model ``name`` (one of :data:`SHIPPED`) inside the package."""
    if name not in SHIPPED:
        raise ConfigError(f"no shipped GGIK model {name!r}; the shipped ones are {SHIPPED}")
    return Path(str(resources.files("robossl_ggik") / "weights" / f"{name}.ckpt"))


def shipped_checkpoint(robot_name: str) -> Path:
    """The shipped model for a robot: its own when there is one, else the multi-robot one."""
    return shipped_path(robot_name if robot_name in SHIPPED else MULTI_ROBOT)


def read_shipped(name: str) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """``(hyper_parameters, state_dict)`` of shipped model ``name``."""
    from robossl.checkpoints import read_checkpoint  # Lightning: only when a model is read

    ckpt = read_checkpoint(shipped_path(name))
    return dict(ckpt["hyper_parameters"]), ckpt["state_dict"]


def load_model(path: str | os.PathLike[str]) -> GGIK:
    """A GGIK model in eval mode from a Lightning or shipped checkpoint, cached per file."""
    from robossl.checkpoints import read_checkpoint
    from robossl_ggik.model import GGIK  # the model module imports this one

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"checkpoint={str(path)!r} does not exist")
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _MODELS:
        ckpt = read_checkpoint(path)
        try:
            model = GGIK(**ckpt["hyper_parameters"])
            model.load_state_dict(ckpt["state_dict"])
        except (KeyError, RuntimeError, TypeError, OSError) as err:
            raise ConfigError(f"checkpoint={str(path)!r} is not a GGIK checkpoint: {err}") from None
        _MODELS[key] = model.eval()
    return _MODELS[key]


def save_shipped(model: GGIK, path: str | os.PathLike[str]) -> Path:
    """Write only hyperparameters and weights (no optimizer state): small and weights-only,
    atomically and with its checksum file."""
    from robossl.checkpoints import write_checkpoint

    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    return write_checkpoint({"hyper_parameters": dict(model.hparams), "state_dict": state}, path)
