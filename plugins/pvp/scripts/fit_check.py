"""How fast a BC policy fits a few demonstrations: teacher-forced error against Adam steps.

The learning check (``experiment=pvp/learning_check``) asks a policy trained on two
demonstrations to replay them closed loop, which needs per-step errors far below the
rack's 1.5 cm tolerance divided by the number of steps. This trains ``BCPolicy`` by plain
Adam on every step of the demonstrations of a demos file (the same loss and batches as the
runner's) and prints the mean teacher-forced translation error (cm) and gripper
disagreement every ``--every`` steps, for each head given.

    .venv/bin/python plugins/pvp/scripts/fit_check.py <demos.hdf5> --steps 600 --heads gmm gaussian
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from robossl_pvp.dataset import FrameWindows
from robossl_pvp.demos import DemoFile
from robossl_pvp.policy import BCPolicy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demos", type=Path)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--heads", nargs="+", default=["gmm", "gaussian"])
    parser.add_argument("--width", type=int, default=8)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--min-std", type=float, default=1e-4, help="the mixture's scale floor")
    args = parser.parse_args()
    torch.set_num_threads(1)
    demos = DemoFile(args.demos, action_dim=7)
    episodes = [demos.episode(i, ["wrist_rgb"]) for i in range(demos.num_demos)]
    data = FrameWindows([e.obs["wrist_rgb"] for e in episodes], [e.actions for e in episodes])
    batch = {k: torch.stack([data[i][k] for i in range(len(data))]) for k in ("frames", "action")}
    actions = np.concatenate([e.actions for e in episodes])
    for head in args.heads:
        torch.manual_seed(0)
        policy = BCPolicy(
            head=head, width=args.width, hidden=(128, 128), lr=args.lr, min_std=args.min_std
        )
        policy.set_action_stats(actions.min(0), actions.max(0))
        optimiser = torch.optim.Adam(policy.parameters(), lr=args.lr)
        gen = torch.Generator().manual_seed(0)
        clock = time.perf_counter()
        for step in range(1, args.steps + 1):
            pick = torch.randint(0, len(data), (args.batch,), generator=gen)
            policy.train()
            optimiser.zero_grad()
            loss = policy.loss(batch["frames"][pick], batch["action"][pick])
            loss.backward()
            optimiser.step()
            if step % args.every == 0:
                act = policy.act(batch["frames"]).numpy()
                cm = 100 * np.linalg.norm(act[:, :3] - actions[:, :3], axis=1).mean()
                grip = float(((act[:, 6] >= 0.5) != (actions[:, 6] >= 0.5)).mean())
                print(
                    f"{head:8s} min_std {args.min_std:g} step {step:5d} loss {loss.item():8.3f} "
                    f"translation {cm:.3f} cm gripper wrong {grip:.2f} "
                    f"({time.perf_counter() - clock:.0f} s)",
                    flush=True,
                )


if __name__ == "__main__":
    main()
