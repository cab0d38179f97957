"""Does the latent distance to the goal order the joint error? (issue 22, the MPC's cost)

Renders the velocity reacher still at a grid of 336 joint poses (24 shoulder x 14 wrist
angles), forms each pose's latent as the MPC evaluator forms its goal latent (4 copies of the
still frame, smoothed), and prints the rank correlation between ``||z - z_goal||`` and the
wrapped joint error to the goal, the mean latent distance per band of joint error, and how many
poses more than 2 rad away lie as close to the goal latent as the farthest pose within 0.5 rad.
About 20 CPU seconds per model.

    OMP_NUM_THREADS=1 MUJOCO_GL=egl python plugins/ssm/scripts/latent_landscape.py RUN_DIR \
        [--ckpt PATH] [--goal 0.5 -0.8]

``RUN_DIR`` is a run of ``experiment=ssm/reacher_velocity`` (its ``.hydra/config.yaml`` builds
the model and the simulator); ``--ckpt`` defaults to its ``checkpoints/best.ckpt``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from scipy.stats import spearmanr

from robossl.build import build, build_simulator
from robossl.checkpoints import load_weights
from robossl_ssm.evaluators.mpc_tracking import goal_latent

GOAL_FRAMES = 4  # as the ssm.mpc evaluator's goal_frames
BANDS = (0, 0.5, 1, 1.5, 2, 2.5, 3, 5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--ckpt", type=Path, default=None)
    parser.add_argument("--goal", type=float, nargs=2, default=(0.5, -0.8))
    args = parser.parse_args()
    cfg = OmegaConf.load(args.run_dir / ".hydra" / "config.yaml")
    simulator = build_simulator(cfg.simulator)
    model = build("model", cfg.model, "model", {"simulator": simulator, "seed": 0}).eval()
    load_weights(model, args.ckpt or args.run_dir / "checkpoints" / "best.ckpt")
    env = simulator(random_state=0)
    env.reset()

    @torch.no_grad()
    def latent(q: np.ndarray) -> torch.Tensor:
        physics = env.physics
        with physics.reset_context():
            physics.data.qpos[:2], physics.data.qvel[:] = q, 0.0
        frame = np.asarray(env.task.get_observation(physics)["image"])
        image = torch.as_tensor(frame, dtype=torch.float32)[None] / 255.0  # one channel
        return goal_latent(model, image, GOAL_FRAMES, None)

    goal = np.asarray(args.goal)
    z_goal = latent(goal)
    poses = np.array(
        [(a, b) for a in np.linspace(-np.pi, np.pi, 25)[:-1] for b in np.linspace(-2.6, 2.6, 14)]
    )
    dist = np.array([float((latent(q) - z_goal).norm()) for q in poses])
    error = np.linalg.norm((poses - goal + np.pi) % (2 * np.pi) - np.pi, axis=1)
    rho = spearmanr(dist, error).statistic
    print(f"{len(poses)} poses; spearman(latent distance, joint error) = {rho:.2f}")
    bands = [
        f"{lo}-{hi}: {dist[(error >= lo) & (error < hi)].mean():.1f}"
        for lo, hi in zip(BANDS[:-1], BANDS[1:], strict=True)
        if ((error >= lo) & (error < hi)).any()
    ]
    print("mean latent distance by joint error (rad):", ", ".join(bands))
    near = dist[error < 0.5].max()
    far = error > 2
    print(
        f"poses > 2 rad away as close as the farthest pose within 0.5 rad ({near:.1f}): "
        f"{int((dist[far] <= near).sum())} of {int(far.sum())}"
    )


if __name__ == "__main__":
    main()
