"""One run, straight through: seed, build, fit, load the best weights, evaluate, write.

``run(cfg)`` is a plain function of a composed config (the CLI only wraps it), so
tests and other programs call it directly.
"""

from __future__ import annotations

import logging
import math
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robossl.build import build, simulator_factory
from robossl.context import EvalContext
from robossl.errors import ConfigError, EvaluatorError, RobosslError
from robossl.results import flat_hparams, log_hparams, write_results

log = logging.getLogger(__name__)


def run(cfg: Any) -> float | None:
    """Execute the run described by ``cfg`` and return its ``optimized_metric``.

    The run dir (``cfg.paths.output_dir``) receives ``metrics.json``, ``results.md``,
    ``tensorboard/``, ``checkpoints/`` and one folder per evaluator.
    """
    import lightning as L

    output_dir = Path(cfg.paths.output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    seed = _check_seed(cfg.get("seed"))
    L.seed_everything(seed, workers=True, verbose=False)

    available: dict[str, Any] = {"seed": seed, "cache_dir": str(cfg.paths.cache_dir)}
    simulator = simulator_factory(cfg.simulator) if cfg.get("simulator") else None
    available["simulator"] = simulator
    datamodule = build("dataset", cfg.dataset, "dataset", available) if cfg.get("dataset") else None
    model = build("model", cfg.model, "model", available) if cfg.get("model") else None

    trainer, checkpointer = _make_trainer(cfg, output_dir)
    evaluate_only, ckpt_path = _checkpoint_plan(cfg, output_dir)
    init_weights = _init_weights_plan(cfg, evaluate_only, ckpt_path)
    if evaluate_only:
        if ckpt_path is not None:
            _require(model, "ckpt", "evaluating a checkpoint needs a `model` to load it into")
            load_weights(model, ckpt_path)
    else:
        _require(model, "fit", "training needs a `model`; set `fit=false` for evaluation only")
        if init_weights is not None:
            load_weights(model, init_weights)
            log.info("Training starts from the weights of %s", init_weights)
        trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True)
        best = checkpointer.best_model_path or checkpointer.last_model_path
        if best:
            load_weights(model, best)

    metrics = _scalar_metrics(trainer.callback_metrics)
    failures: list[tuple[str, BaseException]] = []
    if trainer.global_rank == 0:
        ctx_args = dict(
            cfg=cfg, model=model, datamodule=datamodule, simulator=simulator, trainer=trainer
        )
        eval_metrics, failures = run_evaluators(
            cfg, ctx_args, trainer.logger, output_dir, available
        )
        metrics.update(eval_metrics)
        write_results(output_dir, cfg, metrics, [key for key, _ in failures])
        log_hparams(trainer.logger.experiment, flat_hparams(cfg), metrics)
        trainer.logger.finalize("failed" if failures else "success")
    if failures:
        names = "; ".join(f"{key}: {type(exc).__name__}: {exc}" for key, exc in failures)
        raise EvaluatorError(
            f"Evaluator(s) failed in {output_dir}: {names}. The metrics of the evaluators that ran "
            f"are in {output_dir / 'metrics.json'}; each failure's traceback is in "
            f"<run dir>/<evaluator>/error.txt."
        )
    log.info("Results in %s (metrics.json, results.md)", output_dir)
    log.info("TensorBoard: tensorboard --logdir %s", output_dir / "tensorboard")
    return _optimized(cfg, metrics)


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"`seed` must be an integer, got {seed!r}. Example: `seed=0`.")
    return seed


def _require(obj: Any, key: str, why: str) -> None:
    if obj is None:
        raise ConfigError(f"`{key}`: {why}. Select one with `model=<name>`.")


def _make_trainer(cfg: Any, output_dir: Path) -> tuple[Any, Any]:
    """The Lightning Trainer of ``cfg.trainer`` with the core's logger and checkpointing."""
    from hydra.utils import instantiate
    from lightning.pytorch.callbacks import ModelCheckpoint

    checkpointer = ModelCheckpoint(
        dirpath=output_dir / "checkpoints",
        filename="best",
        monitor=cfg.get("monitor"),
        mode=cfg.get("monitor_mode", "min"),
        save_last=True,
        enable_version_counter=False,
    )
    _check_trainer_args(cfg.trainer)
    try:
        logger = instantiate(cfg.logger, save_dir=str(output_dir))
        trainer = instantiate(
            cfg.trainer, logger=logger, callbacks=[checkpointer], default_root_dir=str(output_dir)
        )
    except Exception as exc:
        raise ConfigError(
            f"Building the Trainer from config node 'trainer' failed: {_root_cause(exc)}. "
            f"Check the `trainer.*` overrides (Lightning Trainer arguments)."
        ) from exc
    return trainer, checkpointer


def _check_trainer_args(node: Any) -> None:
    """Type-check ``trainer.*`` against the Trainer's annotations before Lightning sees them.

    Lightning accepts e.g. ``max_epochs="many"`` at construction and fails deep inside
    ``fit``; checking here turns that into one error naming the key.
    """
    import typing

    import lightning as L

    hints = typing.get_type_hints(L.Trainer.__init__)
    for key, value in node.items():
        if key == "_target_" or key not in hints or value is None:
            continue
        allowed = _accepted(hints[key])
        if allowed is not None and not any(ok(value) for ok in allowed):
            raise ConfigError(
                f"`trainer.{key}={value!r}` does not fit the Trainer argument's type "
                f"{hints[key]}. Fix the override (see Lightning's Trainer documentation)."
            )


def _accepted(annotation: Any) -> list[Any] | None:
    """Predicates for the plain types of an annotation; None when it cannot be checked."""
    import typing

    checks: list[Any] = []
    for arg in typing.get_args(annotation) or (annotation,):
        origin = typing.get_origin(arg)
        if origin is typing.Literal:
            options = typing.get_args(arg)
            checks.append(lambda v, options=options: v in options)
        elif arg is bool:
            checks.append(lambda v: isinstance(v, bool))
        elif arg is int:
            checks.append(lambda v: isinstance(v, int) and not isinstance(v, bool))
        elif arg is float:
            checks.append(lambda v: isinstance(v, int | float) and not isinstance(v, bool))
        elif arg is str:
            checks.append(lambda v: isinstance(v, str))
        elif arg is type(None):
            continue
        elif origin in (list, tuple) or arg in (list, tuple):
            checks.append(lambda v: not isinstance(v, str | int | float))
        else:
            return None
    return checks or None


def _root_cause(exc: BaseException) -> str:
    while exc.__cause__ is not None:
        exc = exc.__cause__
    return f"{type(exc).__name__}: {exc}"


def _checkpoint_plan(cfg: Any, output_dir: Path) -> tuple[bool, Path | None]:
    """``(evaluate_only, checkpoint)`` from ``fit`` and ``ckpt``.

    ``ckpt=last`` resumes training from this run dir's ``checkpoints/last.ckpt``;
    ``ckpt=<path>`` evaluates that checkpoint without training.
    """
    fit, ckpt = cfg.get("fit", True), cfg.get("ckpt")
    if not isinstance(fit, bool):
        raise ConfigError(f"`fit` must be true or false, got {fit!r}.")
    if ckpt is None:
        return not fit, None
    if str(ckpt) == "last":
        path = output_dir / "checkpoints" / "last.ckpt"
        if not path.is_file():
            raise ConfigError(
                f"`ckpt=last`: there is no {path}. Resume an interrupted run in its own dir with "
                f"`robossl resume <run dir>` (or add `hydra.run.dir=<run dir>`)."
            )
        return not fit, path
    path = Path(str(ckpt)).expanduser()
    if not path.is_file():
        raise ConfigError(f"`ckpt={ckpt}`: no such checkpoint file. Give the path of a .ckpt file.")
    return True, path


def _init_weights_plan(cfg: Any, evaluate_only: bool, ckpt_path: Path | None) -> Path | None:
    """The checkpoint whose weights a new training run starts from (``init_weights``).

    Fine-tuning starts a fresh optimiser and schedule, unlike ``ckpt=last``, which restores
    them; asking for both, or for ``init_weights`` without training, is a mistake.
    """
    init = cfg.get("init_weights")
    if init is None:
        return None
    if evaluate_only or ckpt_path is not None:
        raise ConfigError(
            f"`init_weights={init}` starts a new training run from those weights; it cannot be "
            "combined with `fit=false` or `ckpt=...`. Use `ckpt=<path>` alone to evaluate a "
            "checkpoint, `ckpt=last` alone to resume."
        )
    path = Path(str(init)).expanduser()
    if not path.is_file():
        raise ConfigError(
            f"`init_weights={init}`: no such checkpoint file. Give the path of a .ckpt file."
        )
    return path


def load_weights(model: Any, path: str | Path) -> None:
    """Load a Lightning checkpoint's weights into ``model`` (tensors only: weights_only)."""
    import pickle

    import torch

    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
        model.on_load_checkpoint(checkpoint)
        model.load_state_dict(checkpoint["state_dict"])
    except (pickle.UnpicklingError, RuntimeError, KeyError, EOFError, OSError) as exc:
        raise ConfigError(
            f"Checkpoint {path} could not be loaded into {type(model).__name__}: "
            f"{type(exc).__name__}: {str(exc).splitlines()[0]}. Is it a checkpoint of this model?"
        ) from exc


def _scalar_metrics(values: Mapping[str, Any]) -> dict[str, float]:
    out = {}
    for key, value in values.items():
        try:
            out[key] = float(value)
        except (TypeError, ValueError, RuntimeError):
            continue
    return out


def run_evaluators(
    cfg: Any,
    ctx_args: dict[str, Any],
    logger: Any,
    output_dir: Path,
    available: Mapping[str, Any],
) -> tuple[dict[str, float], list[tuple[str, BaseException]]]:
    """Call each evaluator of ``cfg.evaluators`` in order; one failing never stops the rest."""
    metrics: dict[str, float] = {}
    failures: list[tuple[str, BaseException]] = []
    model = ctx_args.get("model")
    if model is not None:
        model.eval()
    writer = logger.experiment
    step = int(getattr(ctx_args["trainer"], "global_step", 0))
    for key, node in (cfg.get("evaluators") or {}).items():
        if node is None:
            continue
        if "name" not in node:
            # An experiment may tune an evaluator the command line did not select.
            log.warning("evaluators.%s sets options but names no plugin; not run", key)
            continue
        folder = output_dir / str(key)
        folder.mkdir(parents=True, exist_ok=True)
        try:
            evaluator = build("evaluator", node, f"evaluators.{key}", available)
            ctx = EvalContext(
                **ctx_args, output_dir=folder, log=writer, seed=available["seed"], key=str(key)
            )
            result = _check_result(evaluator(ctx), str(key))
        except Exception as exc:
            log.error("evaluator %s failed: %s", key, exc)
            (folder / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
            failures.append((str(key), exc))
            continue
        for name, value in result.items():
            metrics[f"eval/{key}/{name}"] = value
            writer.add_scalar(f"eval/{key}/{name}", value, step)
    writer.flush()
    return metrics, failures


def _check_result(result: Any, key: str) -> dict[str, float]:
    if not isinstance(result, Mapping):
        raise RobosslError(f"evaluator {key!r} returned {type(result).__name__}, not a dict")
    try:
        return {str(k): float(v) for k, v in result.items()}
    except (TypeError, ValueError) as exc:
        raise RobosslError(f"evaluator {key!r} returned a non-numeric metric: {exc}") from exc


def _optimized(cfg: Any, metrics: Mapping[str, float]) -> float | None:
    name = cfg.get("optimized_metric")
    if not name:
        return None
    if name not in metrics:
        log.warning("optimized_metric %r is not among the run's metrics %s", name, sorted(metrics))
        return None
    value = metrics[name]
    return value if math.isfinite(value) else None
