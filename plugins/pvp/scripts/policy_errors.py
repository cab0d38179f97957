"""Per-step action error of a trained placing policy on demonstrations, teacher-forced.

Where does a policy that does not place go wrong? This feeds each demonstration's own frame
stacks to a checkpoint (``pvp.bc`` or ``pvp.mean_trajectory``) and prints, per step index,
the mean error of its low-noise action against the recorded one: translation (cm), rotation
(deg) and how often the gripper command (thresholded at 0.5) disagrees, over the training
and the validation split separately. A policy that cannot reproduce its training steps is
under-fitted; one that does but fails on validation steps does not generalise.

    .venv/bin/python plugins/pvp/scripts/policy_errors.py <run dir> [<demos.hdf5>]

Without a demos file the run's own is taken from its config (the dataset cache entry).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from robossl.checkpoints import load_weights
from robossl_pvp.baselines import MeanTrajectory
from robossl_pvp.demos import DemoFile
from robossl_pvp.policy import BCPolicy, stack_frames


def load_model(run: Path):
    cfg = OmegaConf.load(run / ".hydra" / "config.yaml")
    kwargs = {k: v for k, v in OmegaConf.to_container(cfg.model).items() if k != "name"}
    model = (
        MeanTrajectory(**kwargs) if cfg.model.name == "pvp.mean_trajectory" else BCPolicy(**kwargs)
    )
    ckpt = (
        run
        / "checkpoints"
        / ("best.ckpt" if (run / "checkpoints" / "best.ckpt").exists() else "last.ckpt")
    )
    load_weights(model, ckpt)
    return model.eval(), cfg


def demo_errors(model, episode) -> np.ndarray:
    """``(T, 3)``: translation cm, rotation deg, gripper disagreement per step."""
    frames, actions = episode.obs["wrist_rgb"], episode.actions
    if hasattr(model, "start_rollout"):
        model.start_rollout()
    out = []
    for t in range(len(actions)):
        stacked = stack_frames(list(frames[max(0, t - 3) : t + 1]))
        action = model.act(stacked).cpu().numpy()
        diff = action[:6] - actions[t, :6]
        out.append(
            [
                100 * np.linalg.norm(diff[:3]),
                np.degrees(np.linalg.norm(diff[3:])),
                float((action[6] >= 0.5) != (actions[t, 6] >= 0.5)),
            ]
        )
    return np.array(out)


def row(errors: np.ndarray) -> str:
    """Mean translation, rotation and gripper disagreement of ``(n, 3)`` errors."""
    return f"{errors[:, 0].mean():6.2f} | {errors[:, 1].mean():6.2f} | {errors[:, 2].mean():.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("demos", type=Path, nargs="?")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model, cfg = load_model(args.run)
    path = args.demos or next(Path(cfg.paths.cache_dir).glob("pvp-demos-*/demos.hdf5"))
    demos = DemoFile(path, action_dim=7)
    print(f"{args.run} on {path}")
    for split in ("train", "valid"):
        indices = demos.mask(split)
        if not indices:
            continue
        errors = [demo_errors(model, demos.episode(i, ["wrist_rgb"])) for i in indices]
        length = max(len(e) for e in errors)
        print(
            f"\n{split} ({len(indices)} demos): step | translation cm | rotation deg | "
            "gripper wrong"
        )
        for t in range(length):
            at = np.array([e[t] for e in errors if len(e) > t])
            print(f"{t:3d} | " + row(at))
        print("all | " + row(np.concatenate(errors)))
        moves = np.concatenate(
            [np.linalg.norm(demos.episode(i, []).actions[:, :3], axis=1) for i in indices]
        )
        print(f"(recorded moves: mean {100 * moves.mean():.2f} cm per step)")


if __name__ == "__main__":
    main()
