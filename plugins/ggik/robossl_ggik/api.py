"""``solve``: the public GGIK entry point (sample with a trained model, optionally refine).

Without ``checkpoint`` the shipped model is used: ``data/ggik/<robot>.ckpt`` when one was
trained for that robot, else the multi-robot ``data/ggik/multi_robot.ckpt``. The data folder
is ``$ROBOSSL_DATA`` when set, else the repository's ``data/`` beside ``plugins/``.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from robossl.errors import ConfigError
from robossl_ggik import kinematics as kin
from robossl_ggik import robots as robots_mod
from robossl_ggik.model import GGIK
from robossl_ggik.sampling import Solutions, check_counts, sample_configurations, select_best

MULTI_ROBOT = "multi_robot"
_MODELS: dict[tuple[str, float], GGIK] = {}


def data_dir() -> Path:
    """The folder holding ``ggik/*.ckpt``: ``$ROBOSSL_DATA`` or the repository's ``data/``."""
    env = os.environ.get("ROBOSSL_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / "data"


def shipped_checkpoint(robot_name: str) -> Path:
    """The shipped checkpoint for a robot: its own model, else the multi-robot one.

    Raises:
        ConfigError: neither file exists; the message lists where it looked.
    """
    folder = data_dir() / "ggik"
    candidates = [folder / f"{robot_name}.ckpt", folder / f"{MULTI_ROBOT}.ckpt"]
    for path in candidates:
        if path.is_file():
            return path
    raise ConfigError(
        f"no GGIK checkpoint for robot {robot_name!r}: looked for "
        f"{', '.join(str(p) for p in candidates)}. Pass checkpoint=<path to a .ckpt>, set "
        f"ROBOSSL_DATA to a folder holding ggik/<robot>.ckpt, or train one "
        f"(docs/results/ggik_training.md)."
    )


def load_model(path: str | os.PathLike[str]) -> GGIK:
    """A GGIK model from a Lightning or shipped checkpoint (``weights_only=True``), cached."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"checkpoint={str(path)!r} does not exist")
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _MODELS:
        try:
            ckpt = torch.load(path, map_location="cpu", weights_only=True)
            model = GGIK(**ckpt["hyper_parameters"])
            model.load_state_dict(ckpt["state_dict"])
        except (KeyError, RuntimeError, TypeError, OSError) as err:
            raise ConfigError(f"checkpoint={str(path)!r} is not a GGIK checkpoint: {err}") from None
        _MODELS[key] = model.eval()
    return _MODELS[key]


def save_shipped(model: GGIK, path: str | os.PathLike[str]) -> Path:
    """Write only hyperparameters and weights (no optimizer state): small and weights-only."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save({"hyper_parameters": dict(model.hparams), "state_dict": state}, tmp)
    tmp.replace(path)
    return path


def _as_robot(robot) -> robots_mod.Robot:
    if isinstance(robot, str):
        return robots_mod.get(robot)
    if not isinstance(robot, robots_mod.Robot):
        raise ConfigError(
            f"robot must be a robossl_ggik.robots.Robot or a robot name, got {type(robot).__name__}"
        )
    return robot


def _as_goals(goals) -> torch.Tensor:
    goals = torch.as_tensor(goals, dtype=torch.float64)
    if goals.shape == (4, 4):
        goals = goals[None]
    if goals.dim() != 3 or goals.shape[-2:] != (4, 4):
        raise ConfigError(f"goals must have shape (G, 4, 4), got {tuple(goals.shape)}")
    if not torch.isfinite(goals).all():
        raise ConfigError("goals contain NaN or inf")
    kin.check_poses(goals, "goals")
    return goals


def solve(
    robot,
    goals,
    num_samples: int = 32,
    keep: int = 32,
    refine: bool = False,
    checkpoint: str | os.PathLike[str] | None = None,
    *,
    refine_iters: int = 100,
    generator: torch.Generator | None = None,
) -> Solutions:
    """Solve IK for a batch of goal poses with GGIK (Algorithm 1).

    Args:
        robot: a :class:`~robossl_ggik.robots.Robot` or a robot name (``"panda"``).
        goals: ``(G, 4, 4)`` (or one ``(4, 4)``) homogeneous end-effector poses.
        num_samples: ``N``, samples drawn per goal (all goals and samples in one pass).
        keep: ``M``, the best samples kept per goal.
        refine: polish the kept samples with the batched local solver.
        checkpoint: a checkpoint path; default: the shipped model for this robot.
        refine_iters: local-solver iterations when ``refine`` is set.
        generator: torch generator for reproducible samples.

    Returns:
        :class:`~robossl_ggik.sampling.Solutions` with ``q (G, keep, dof)`` sorted by pose
        error and ``pos_err``/``rot_err (G, keep)`` in metres/radians. Unreachable goals
        give the best effort and its errors, no exception.

    Raises:
        ConfigError: bad robot, goals, counts or checkpoint, naming the argument.
    """
    robot = _as_robot(robot)
    goals = _as_goals(goals)
    check_counts(num_samples, keep)
    path = Path(checkpoint) if checkpoint is not None else shipped_checkpoint(robot.name)
    model = load_model(path)
    q = sample_configurations(model, robot, goals, num_samples, generator)
    best = select_best(robot, q, goals, keep)
    if not refine:
        return best
    from robossl_ggik.local_solver import solve_local

    q = solve_local(robot, goals, best.q, iters=refine_iters).q
    return select_best(robot, q, goals, keep)


def summarize(
    robot,
    checkpoint,
    num_goals: int = 200,
    num_samples: int = 32,
    keep: int = 32,
    refine: bool = False,
    seed: int = 0,
    refine_iters: int = 100,
) -> dict[str, float]:
    """Table 4.1's statistics for random reachable goals of one robot, plus a random baseline.

    Per goal: mean/min/max over the ``keep`` samples; then mean, Q1, Q3 over goals (mm, deg).
    ``random_*``: the same for uniformly random configurations inside the limits.
    """
    robot = _as_robot(robot)
    gen = torch.Generator().manual_seed(seed)
    goals = robot.fk(robot.sample(num_goals, gen))
    res = solve(
        robot,
        goals,
        num_samples,
        keep,
        refine,
        checkpoint,
        refine_iters=refine_iters,
        generator=gen,
    )
    rand_q = robot.sample(num_goals * keep, gen).reshape(num_goals, keep, -1)
    rand_pos, rand_rot = kin.pose_error(robot.fk(rand_q), goals[:, None])
    from robossl_ggik.evaluators.tables import error_stats  # the evaluators' table statistics

    out: dict[str, float] = {}
    for name, pos, rot in (("", res.pos_err, res.rot_err), ("random_", rand_pos, rand_rot)):
        for unit, err in (("pos_mm", 1e3 * pos), ("rot_deg", torch.rad2deg(rot))):
            out.update({f"{name}{unit}_{k}": v for k, v in error_stats(err).items()})
    best_ok = (res.pos_err[:, 0] < 1e-3) & (torch.rad2deg(res.rot_err[:, 0]) < 1.0)
    out["best_within_1mm_1deg"] = float(best_ok.double().mean())
    return out


def main(argv: list[str] | None = None) -> None:
    """Command line: ``export`` a run's checkpoint, ``evaluate`` a shipped model.

    ``python -m robossl_ggik.api export RUN/checkpoints/last.ckpt data/ggik/panda.ckpt``
    turns a Lightning checkpoint into the small shipped form (weights and hyperparameters
    only, loadable with ``weights_only=True``).
    ``python -m robossl_ggik.api evaluate panda --goals 200`` prints Table 4.1's statistics.
    """
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m robossl_ggik.api")
    sub = parser.add_subparsers(dest="command", required=True)
    export = sub.add_parser("export", help="Lightning checkpoint -> shipped checkpoint")
    export.add_argument("source")
    export.add_argument("target")
    ev = sub.add_parser("evaluate", help="errors on random reachable goals (Table 4.1)")
    ev.add_argument("robot")
    ev.add_argument("--checkpoint", default=None)
    ev.add_argument("--goals", type=int, default=200)
    ev.add_argument("--samples", type=int, default=32)
    ev.add_argument("--keep", type=int, default=32)
    ev.add_argument("--refine", action="store_true")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--refine-iters", type=int, default=100)
    args = parser.parse_args(argv)
    if args.command == "export":
        print(save_shipped(load_model(args.source), args.target))
        return
    stats = summarize(
        args.robot,
        args.checkpoint,
        args.goals,
        args.samples,
        args.keep,
        args.refine,
        args.seed,
        args.refine_iters,
    )
    print(json.dumps({k: round(v, 3) for k, v in stats.items()}, indent=1))


if __name__ == "__main__":
    main()
