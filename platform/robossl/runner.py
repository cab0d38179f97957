"""One run, straight through: check, seed, build, fit, load the best weights, evaluate, write.

A model with an ``after_fit`` hook (:mod:`robossl.after_fit`) measures its trained weights
between fit and the evaluators; the core saves the result into the checkpoints.

``run(cfg)`` is a plain function of a composed config (the CLI only wraps it), so tests
and other programs call it directly. Everything a user can get wrong is checked before
training starts: the top-level keys, every plugin's arguments (evaluators included), what
each evaluator needs of the run, the checkpoint to resume or evaluate.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robossl.after_fit import MeasuresAfterFit, measure_after_fit
from robossl.build import build, build_simulator, check_nodes, evaluator_nodes
from robossl.checkpoints import LoadedCheckpoint, load_weights
from robossl.configs import check_choices
from robossl.errors import ConfigError, EvaluatorError, PluginError
from robossl.evaluation import (
    check_metrics,
    derived_seed,
    markdown_table,
    restore_model,
    seed_name,
)
from robossl.needs import RunParts, check_evaluators
from robossl.options import RunOptions, check_added_keys, read_options
from robossl.provenance import Provenance
from robossl.results import log_headline_scalars, log_hparams, run_hparams, write_results
from robossl.rundir import RunDir
from robossl.summary import EvaluatorSummary, console_summary, headline_metrics, summarise
from robossl.threads import apply_threads, parallel_jobs, resolve_threads, simulation_cores

log = logging.getLogger(__name__)


def run(cfg: Any) -> float | None:
    """Execute the run described by ``cfg`` and return its ``optimized_metric``.

    The run dir (``cfg.paths.output_dir``) receives ``metrics.json``, ``results.md``,
    ``tensorboard/``, ``checkpoints/`` and one folder per evaluator.
    """
    rundir = RunDir(Path(cfg.paths.output_dir))
    fresh = not rundir.checkpoints.exists() and not rundir.is_finished()
    try:
        return _run(cfg, rundir)
    except (ConfigError, PluginError):
        if fresh:  # a mistake leaves nothing behind: no run dir, no TensorBoard run
            rundir.discard()
        raise


def _run(cfg: Any, rundir: RunDir) -> float | None:
    import lightning as L
    import torch

    provenance = Provenance.start()
    options = read_options(cfg)
    _check_command_line(cfg)
    jobs = parallel_jobs()
    apply_threads(resolve_threads(options.threads, jobs))
    torch.set_float32_matmul_precision(options.matmul_precision)
    plan = _checkpoint_plan(options, rundir, cfg)
    if plan.nothing_to_do:
        return _already_finished(rundir, options)
    _require_model(cfg, plan)
    check_nodes(cfg)
    rundir.path.mkdir(parents=True, exist_ok=True)
    L.seed_everything(options.seed, workers=True, verbose=False)

    available: dict[str, Any] = {"seed": options.seed, "cache_dir": str(cfg.paths.cache_dir)}
    simulator = (
        build_simulator(cfg.simulator, simulation_cores(options.threads, jobs))
        if cfg.get("simulator")
        else None
    )
    available["simulator"] = simulator
    datamodule = build("dataset", cfg.dataset, "dataset", available) if cfg.get("dataset") else None
    model = build("model", cfg.model, "model", available) if cfg.get("model") else None
    evaluators = build_evaluators(cfg, available)
    check_evaluators(evaluators, RunParts(model, datamodule, simulator))

    from robossl.training import make_trainer

    trainer, watch = make_trainer(cfg, options, rundir, resume=plan.resume)
    if plan.evaluate_only:
        if plan.checkpoint is not None:
            load_weights(model, plan.checkpoint)
    else:
        if plan.init_weights is not None:
            load_weights(model, plan.checkpoint)
            log.info("Training starts from the weights of %s", plan.init_weights)
        watch.fit(trainer, model, datamodule, plan.path)
        best = watch.best_path()
        if best and isinstance(model, MeasuresAfterFit):  # ends with the weights of best
            final, kept = Path(best), watch.kept_checkpoints()
            measure_after_fit(model, datamodule, kept, final, trainer.is_global_zero)
        elif best:
            load_weights(model, best)

    metrics = _scalar_metrics(trainer.callback_metrics)
    failures: list[tuple[str, BaseException]] = []
    if trainer.global_rank == 0:
        ctx_args = dict(
            cfg=cfg, model=model, datamodule=datamodule, simulator=simulator, trainer=trainer
        )
        writer = trainer.logger.experiment
        eval_metrics, failures, summaries = run_evaluators(
            evaluators, ctx_args, writer, rundir.path, options
        )
        metrics.update(eval_metrics)
        provenance.write(rundir.provenance_file)
        claims = _claims_decided(metrics, cfg)
        write_results(rundir, metrics, [key for key, _ in failures], summaries, claims)
        headline = headline_metrics(summaries)
        log_headline_scalars(writer, headline, trainer.global_step)
        log_hparams(
            writer,
            run_hparams(cfg),
            {**_final_training(metrics), **headline},
            options.optimized_metric,
            metrics,
        )
        trainer.logger.finalize("failed" if failures else "success")
        print(
            console_summary(
                summaries, str(rundir.path), str(rundir.tensorboard), options.note, claims
            )
        )
    watch.report_divergence()
    if failures:
        names = "; ".join(f"{key}: {type(exc).__name__}: {exc}" for key, exc in failures)
        raise EvaluatorError(
            f"Evaluator(s) failed in {rundir.path}: {names}. The metrics of the evaluators that "
            f"ran are in {rundir.metrics_file}; each failure's traceback is in "
            f"<run dir>/<evaluator>/error.txt."
        )
    return _optimized(options, metrics)


def _claims_decided(metrics: dict[str, float], cfg: Mapping[str, Any]) -> list:
    """The declared claims this run's metrics and config decide (the console summary and
    results.md show them); none when a claims file is broken (``robossl plugins check``
    names it), so a run never fails over the registry."""
    from robossl.claims.table import decided_by_run

    try:
        return decided_by_run(metrics, cfg)
    except ConfigError as exc:
        log.warning("claims not decided: %s", exc)
        return []


def _final_training(metrics: Mapping[str, float]) -> dict[str, float]:
    """The final ``val/`` metrics (and ``train/`` ones when nothing is validated)."""
    val = {k: v for k, v in metrics.items() if k.startswith("val/") and math.isfinite(v)}
    train = {k: v for k, v in metrics.items() if k.startswith("train/") and math.isfinite(v)}
    return val or train


def _check_command_line(cfg: Any) -> None:
    """Fail when the composed run selected a config file that two plugins ship, or when the
    command line added a key (``+key=...``) that no config defines."""
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        check_choices(dict(HydraConfig.get().runtime.choices))
        check_added_keys(cfg, list(HydraConfig.get().overrides.task))


def _require_model(cfg: Any, plan: CheckpointPlan) -> None:
    """Fail before anything is built when training or a checkpoint needs a model the run lacks."""
    if cfg.get("model"):
        return
    if not plan.evaluate_only:
        key, why = "fit", "training needs a `model`; set `fit=false` to only evaluate"
    elif plan.checkpoint is not None:
        key, why = "ckpt", "evaluating a checkpoint needs a `model` to load it into"
    else:
        return
    raise ConfigError(f"`{key}`: {why}. Select one with `model=<name>`.")


@dataclass(frozen=True)
class CheckpointPlan:
    """What the run does with checkpoints, decided (and checked) before anything is built.

    Attributes:
        evaluate_only: skip training (``fit=false``, or ``ckpt=<path>``).
        path: the checkpoint to resume (``ckpt=last``) or evaluate; None for neither.
        init_weights: the checkpoint whose weights a new training run starts from.
        checkpoint: the contents of ``path`` or ``init_weights``, read and verified once
            here and handed to the model (or, for a resume, to Lightning) once.
        nothing_to_do: ``ckpt=last`` of a run that already finished all its epochs.
    """

    evaluate_only: bool
    path: Path | None = None
    init_weights: Path | None = None
    checkpoint: LoadedCheckpoint | None = None
    nothing_to_do: bool = False

    @property
    def resume(self) -> LoadedCheckpoint | None:
        """The checkpoint training resumes from (its logger step continues the curves)."""
        return self.checkpoint if self.path is not None and not self.evaluate_only else None


def _checkpoint_plan(options: RunOptions, rundir: RunDir, cfg: Any) -> CheckpointPlan:
    """The :class:`CheckpointPlan` of ``fit``, ``ckpt`` and ``init_weights``.

    ``ckpt=last`` resumes training from this run dir's ``checkpoints/last.ckpt``;
    ``ckpt=<path>`` evaluates that checkpoint without training; ``init_weights=<path>``
    fine-tunes (fresh optimiser and schedule). The checkpoint is read and verified here,
    once per run, so a missing, damaged or foreign file is one clear error before anything
    is built; the plan carries its contents to where they are used.
    """
    if options.init_weights is not None:
        if not options.fit or options.ckpt is not None:
            raise ConfigError(
                f"`init_weights={options.init_weights}` starts a new training run from those "
                "weights; it cannot be combined with `fit=false` or `ckpt=...`. Use "
                "`ckpt=<path>` alone to evaluate a checkpoint, `ckpt=last` alone to resume."
            )
        init = _existing(options.init_weights, "init_weights")
        return CheckpointPlan(
            evaluate_only=False, init_weights=init, checkpoint=LoadedCheckpoint.read(init)
        )
    if options.ckpt is None:
        return CheckpointPlan(evaluate_only=not options.fit)
    if options.ckpt == "last":
        if not rundir.last_checkpoint.is_file():
            raise ConfigError(
                f"`ckpt=last`: there is no {rundir.last_checkpoint}. Resume an interrupted run in "
                f"its own dir with `robossl resume <run dir>` (or add `hydra.run.dir=<run dir>`)."
            )
        state = LoadedCheckpoint.read(rundir.last_checkpoint)
        done = rundir.is_finished() and _trained_out(state, cfg.trainer)
        return CheckpointPlan(
            evaluate_only=not options.fit,
            path=rundir.last_checkpoint,
            checkpoint=None if done else state,
            nothing_to_do=done,
        )
    path = _existing(options.ckpt, "ckpt")
    return CheckpointPlan(evaluate_only=True, path=path, checkpoint=LoadedCheckpoint.read(path))


def _existing(value: str, key: str) -> Path:
    path = Path(value).expanduser()
    if not path.is_file():
        raise ConfigError(
            f"`{key}={value}`: no such checkpoint file. Give the path of a .ckpt file."
        )
    return path


def _trained_out(state: LoadedCheckpoint, trainer_cfg: Any) -> bool:
    """Whether a checkpoint already holds every epoch (and step) the trainer config asks for."""
    max_epochs, max_steps = trainer_cfg.get("max_epochs"), trainer_cfg.get("max_steps", -1)
    if max_steps is not None and max_steps > 0:
        return state.global_step >= max_steps
    return max_epochs is not None and state.epoch + 1 >= max_epochs


def _already_finished(rundir: RunDir, options: RunOptions) -> float | None:
    log.info(
        "%s already finished every epoch it was asked for; nothing to resume, its results are "
        "unchanged. To train longer, resume with a larger `trainer.max_epochs`.",
        rundir.path,
    )
    return _optimized(options, rundir.metrics())


def build_evaluators(cfg: Any, available: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """Every selected evaluator, built (and its arguments checked) before training starts."""
    built = []
    for key, node in evaluator_nodes(cfg):
        if "name" not in node:
            # An experiment may tune an evaluator the command line did not select.
            log.warning(
                "evaluators.%s sets options but is not selected (add %s to `evaluators=[...]`); "
                "not run",
                key,
                key.replace(".", "_"),
            )
            continue
        built.append((str(key), build("evaluator", node, f"evaluators.{key}", available)))
    return built


def _scalar_metrics(values: Mapping[str, Any]) -> dict[str, float]:
    out = {}
    for key, value in values.items():
        try:
            out[key] = float(value)
        except (TypeError, ValueError, RuntimeError):
            continue
    return out


def run_evaluators(
    evaluators: list[tuple[str, Any]],
    ctx_args: dict[str, Any],
    writer: Any,
    output_dir: Path,
    options: RunOptions,
) -> tuple[dict[str, float], list[tuple[str, BaseException]], list[EvaluatorSummary]]:
    """Call each evaluator in turn; one failing never stops the rest.

    Each one sees the model in eval mode on the same device and global generators seeded
    from the run seed and its key, so their order does not change their results; its
    metrics go to TensorBoard once, as one Markdown table.
    """
    import traceback

    import lightning as L

    from robossl.context import EvalContext

    metrics: dict[str, float] = {}
    failures: list[tuple[str, BaseException]] = []
    summaries: list[EvaluatorSummary] = []
    model = ctx_args.get("model")
    device = _prepare(model)
    for key, evaluator in evaluators:
        folder = output_dir / key
        folder.mkdir(parents=True, exist_ok=True)
        L.seed_everything(derived_seed(options.seed, seed_name(key)) % 2**32, verbose=False)
        ctx = EvalContext(
            **ctx_args, output_dir=folder, log=writer, seed=options.seed, key=key, device=device
        )
        try:
            result = check_metrics(evaluator(ctx), key)
        except Exception as exc:
            log.error("evaluator %s failed: %s", key, exc)
            (folder / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
            failures.append((key, exc))
            summaries.append(summarise(key, evaluator, {}, f"{type(exc).__name__}: {exc}"))
            continue
        finally:
            if model is not None:
                changed = restore_model(model, device)
                if changed:
                    log.warning(
                        "evaluator %s %s; the core restored it. Use robossl.evaluation.model_state "
                        "to change the shared model's mode or device.",
                        key,
                        " and ".join(changed),
                    )
        metrics.update({f"eval/{key}/{name}": value for name, value in result.items()})
        summaries.append(summarise(key, evaluator, result))
        rows = [{"metric": name, "value": value} for name, value in result.items()]
        if rows:
            writer.add_text(f"eval/{key}", markdown_table(rows, ".6g"))
    writer.flush()
    return metrics, failures, summaries


def _prepare(model: Any) -> Any:
    """Put the model in eval mode; return the device it is on (None without parameters)."""
    if model is None:
        return None
    model.eval()
    parameter = next(iter(model.parameters()), None)
    return None if parameter is None else parameter.device


def _optimized(options: RunOptions, metrics: Mapping[str, float]) -> float | None:
    name = options.optimized_metric
    if not name:
        return None
    if name not in metrics:
        log.warning("optimized_metric %r is not among the run's metrics %s", name, sorted(metrics))
        return None
    value = metrics[name]
    return value if math.isfinite(value) else None
