"""IK problems for GGIK (dissertation section 4.7.1) as a LightningDataModule.

Each problem is a robot and a joint configuration drawn uniformly inside its limits; its
forward kinematics gives the goal, so every problem is feasible. Three kinds of data set:

- one named robot (``robots: panda``): the individual-robot models of Table 4.1;
- a list of names (``robots: [ur10, kuka, lwa4d, lwa4p, panda]``): problems spread evenly
  over them, the multi-robot model of Table 4.2;
- ``robots: random``: a new Algorithm-2 robot for every problem (DOF from ``random_dof``),
  the generalisation experiment of Table 4.3.

The cache holds only what determines a problem (robot index or DH table, and ``q``: tens of
bytes each), so the paper's 4.096 M problems stay a few hundred MB. Graphs are built per
batch in ``collate`` with the batched builders of ``graph.py``.

What evaluators read is public and documented here: :attr:`IKProblems.robots`,
:meth:`IKProblems.sampling_robot` (the limits the problems were drawn in) and
:meth:`IKProblems.held_out_goals`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import lightning as L
import torch
from torch.utils.data import DataLoader, Dataset

from robossl.errors import ConfigError
from robossl.validation import NonNegativeInt, PositiveInt, validated
from robossl_ggik.arguments import DOFs
from robossl_ggik.graph import graph_batch, graph_from_config
from robossl_robots import kinematics as kin
from robossl_robots import robots as robots_mod

DATA_VERSION = "1"


class _Indices(Dataset):
    """Problem indices; the batch is assembled in :meth:`IKProblems.collate`."""

    def __init__(self, start: int, stop: int):
        self.start, self.stop = start, stop

    def __len__(self) -> int:
        return self.stop - self.start

    def __getitem__(self, i: int) -> int:
        return self.start + i


def _identity_pad(links: torch.Tensor, max_dof: int) -> torch.Tensor:
    """Pad ``(B, dof, 4, 4)`` links with identities to ``max_dof`` joints."""
    b, dof = links.shape[:2]
    eye = torch.eye(4, dtype=links.dtype).expand(b, max_dof - dof, 4, 4)
    return torch.cat([links, eye], dim=1)


def chains_from_dh(
    a: torch.Tensor, d: torch.Tensor, alpha: torch.Tensor, dof: torch.Tensor
) -> kin.KinematicChain:
    """Standard-DH chains ``(B,)`` of mixed DOF (tables padded), padded with identity links."""
    max_dof = a.shape[-1]
    base = torch.empty(a.shape[0], 4, 4, dtype=a.dtype)
    links = torch.empty(a.shape[0], max_dof, 4, 4, dtype=a.dtype)
    for k in dof.unique().tolist():
        m = dof == k
        c = kin.chain_from_dh(a[m, :k], d[m, :k], alpha[m, :k], None, "standard")
        base[m], links[m] = c.base, _identity_pad(c.links, max_dof)
    return kin.KinematicChain(base, links)


class IKProblems(L.LightningDataModule):
    """IK problems of one robot, a list of robots, or random robots; cached by the core."""

    @validated
    def __init__(
        self,
        robots: str | Sequence[str] = "panda",
        random_dof: DOFs = (6, 7),
        joint_limits: bool = True,
        num_train: PositiveInt = 512_000,
        num_val: NonNegativeInt = 10_000,
        batch_size: PositiveInt = 128,
        num_workers: NonNegativeInt = 0,
        cache_dir: str | None = None,
        seed: int = 0,
    ):
        """Check the config; generation happens in :meth:`setup` (once, through the cache).

        Args:
            robots: a robot name, a list of names, or ``"random"``.
            random_dof: DOFs drawn uniformly for random robots.
            joint_limits: sample inside each robot's limits; False: the whole circle.
            num_train: training problems.
            num_val: validation problems.
            batch_size: problems per batch.
            num_workers: DataLoader workers.
            cache_dir: the core's dataset cache (injected); None keeps data in memory only.
            seed: generator seed (injected from the run's seed).
        """
        super().__init__()
        self.random = isinstance(robots, str) and robots == "random"
        names = [] if self.random else ([robots] if isinstance(robots, str) else list(robots))
        if not self.random and not names:
            raise ConfigError("dataset.robots is empty: give a robot name, a list, or 'random'")
        self.robot_list = [robots_mod.get(n) for n in names]  # ConfigError on unknown names
        self.random_dof = [int(k) for k in random_dof]
        self.names = names
        self.joint_limits = bool(joint_limits)
        self.num_train, self.num_val = int(num_train), int(num_val)
        self.batch_size, self.num_workers = int(batch_size), int(num_workers)
        self.cache_dir, self.seed = cache_dir, int(seed)
        self.data: dict[str, torch.Tensor] | None = None
        if self.random:
            self.max_dof = max(self.random_dof)
        else:
            self.max_dof = max(r.dof for r in self.robot_list)
            self._chains, self._lower, self._upper, self._dofs = robots_mod.stack(self.robot_list)

    # ----------------------------------------------------------------- for evaluators
    @property
    def robots(self) -> list[robots_mod.Robot]:
        """The named robots of the problems; [] for ``robots: random`` (a new one each)."""
        return list(self.robot_list)

    def sampling_robot(self, robot: robots_mod.Robot) -> robots_mod.Robot:
        """``robot`` with the limits these problems were drawn in: its own, or the whole
        circle with ``joint_limits: false`` (so fresh test goals come from the same law)."""
        if self.joint_limits:
            return robot
        full = torch.full((robot.dof,), math.pi, dtype=torch.float64)
        return dataclasses.replace(robot, lower=-full, upper=full)

    def held_out_goals(self, robot_name: str, num: int) -> torch.Tensor | None:
        """Up to ``num`` validation goals ``(P, 4, 4)`` of one named robot, in split order.

        None when the dataset lacks that robot or has no validation split. Generates (or
        reads the cache) on first use, like :meth:`setup`.
        """
        index = next((i for i, r in enumerate(self.robot_list) if r.name == robot_name), None)
        if index is None or self.num_val == 0:
            return None
        self.setup("test")
        idx, goals = self.problems("val")
        mine = (self.data["robot"][idx] == index).nonzero().flatten()[:num]
        return goals[mine] if mine.numel() else None

    # ----------------------------------------------------------------- generation
    def config(self) -> dict:
        """Everything that determines the data (the cache key)."""
        return {
            "robots": "random" if self.random else self.names,
            "random_dof": self.random_dof if self.random else None,
            "joint_limits": self.joint_limits,
            "num_train": self.num_train,
            "num_val": self.num_val,
            "seed": self.seed,
        }

    def generate(self) -> dict[str, torch.Tensor]:
        """Draw all problems: ``q (P, max_dof)``, ``dof (P,)`` and the robot of each."""
        total = self.num_train + self.num_val
        gen = torch.Generator().manual_seed(self.seed)
        out: dict[str, torch.Tensor] = {}
        if self.random:
            dof = torch.tensor(self.random_dof)[
                torch.randint(len(self.random_dof), (total,), generator=gen)
            ]
            a = torch.zeros(total, self.max_dof, dtype=torch.float64)
            d, alpha = torch.zeros_like(a), torch.zeros_like(a)
            for k in dof.unique().tolist():
                m = dof == k
                t = robots_mod.random_dh(int(m.sum()), k, gen)
                a[m, :k], d[m, :k], alpha[m, :k] = t["a"], t["d"], t["alpha"]
            out.update(a=a, d=d, alpha=alpha)
            lower = torch.full((total, self.max_dof), -math.pi, dtype=torch.float64)
            upper = -lower
        else:
            # even spread over the robots, in random order
            robot = torch.arange(total) % len(self.robot_list)
            robot = robot[torch.randperm(total, generator=gen)]
            dof = self._dofs[robot]
            out["robot"] = robot
            if self.joint_limits:
                lower, upper = self._lower[robot], self._upper[robot]
            else:
                lower = torch.full((total, self.max_dof), -math.pi, dtype=torch.float64)
                upper = -lower
        u = torch.rand(total, self.max_dof, generator=gen, dtype=torch.float64)
        q = lower + u * (upper - lower)
        q = q * (torch.arange(self.max_dof) < dof[:, None])  # padded joints at 0
        out.update(q=q, dof=dof)
        return out

    def _build(self, folder: Path) -> None:
        torch.save(self.generate(), folder / "problems.pt")

    def prepare_data(self) -> None:
        """Generate once into the cache (no-op without a cache dir)."""
        if self.cache_dir is not None:
            self._cached_path()

    def _cached_path(self) -> Path:
        from robossl.cache import get_or_build

        folder = get_or_build(
            self.cache_dir,
            "ggik-ik-problems",
            self.config(),
            DATA_VERSION,
            self._build,
        )
        return folder / "problems.pt"

    def setup(self, stage: str | None = None) -> None:
        if self.data is not None:
            return
        if self.cache_dir is None:
            self.data = self.generate()
        else:
            self.data = torch.load(self._cached_path(), weights_only=True)

    # ----------------------------------------------------------------- batches
    def chains(self, idx: torch.Tensor) -> kin.KinematicChain:
        """Kinematic chains ``(B,)`` (padded to ``max_dof``) of the problems ``idx``."""
        assert self.data is not None, "call setup() first"
        if self.random:
            dh = [self.data[k][idx] for k in ("a", "d", "alpha")]
            return chains_from_dh(*dh, self.data["dof"][idx])
        return self._chains[self.data["robot"][idx]]

    def graphs(self, idx: torch.Tensor, dtype: torch.dtype = torch.float32):
        """The full distance graphs of problems ``idx`` as a dict of tensors (the model's batch)."""
        assert self.data is not None, "call setup() first"
        q, dof = self.data["q"][idx], self.data["dof"][idx]
        g = graph_batch(graph_from_config(self.chains(idx), q, dof))
        return {k: v.to(dtype) if v.is_floating_point() else v for k, v in g.items()}

    def collate(self, indices: list[int]) -> dict[str, torch.Tensor]:
        return self.graphs(torch.as_tensor(indices))

    def _loader(self, start: int, stop: int, shuffle: bool) -> DataLoader:
        return DataLoader(
            _Indices(start, stop),
            batch_size=self.batch_size,
            shuffle=shuffle,
            num_workers=self.num_workers,
            collate_fn=self.collate,
            drop_last=shuffle and stop - start > self.batch_size,
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader(0, self.num_train, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.num_train, self.num_train + self.num_val, shuffle=False)

    def problems(self, split: str = "val") -> tuple[torch.Tensor, torch.Tensor]:
        """Indices and goals ``(P, 4, 4)`` (float64) of a split, for evaluators."""
        assert self.data is not None, "call setup() first"
        lo, hi = (
            (0, self.num_train)
            if split == "train"
            else (self.num_train, self.num_train + self.num_val)
        )
        idx = torch.arange(lo, hi)
        chains = self.chains(idx)
        return idx, kin.fk_chain(chains, self.data["q"][idx])
