"""Robots of chapter 4: five commercial arms, randomised DH robots (Algorithm 2), URDF chains.

A :class:`Robot` is a named :class:`~robossl_robots.kinematics.KinematicChain` (float64) with joint
limits. ``fk``/``frames``/``jacobian`` return tensors in the dtype of ``q``, batched over any
leading dimensions, so one robot can be evaluated on a (goals x samples) batch in one call.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from robossl.errors import ConfigError
from robossl_robots import kinematics as kin
from robossl_robots.kinematics import KinematicChain

PI = math.pi
HALF_PI = math.pi / 2

# DH tables of section 4.7.1 (REFERENCE.md). a and d in metres, alpha in radians.
_TABLES: dict[str, dict] = {
    "ur10": dict(
        a=[0, -0.612, -0.5723, 0, 0, 0],
        d=[0.1273, 0, 0, 0.163941, 0.1157, 0.0922],
        alpha=[HALF_PI, 0, 0, HALF_PI, -HALF_PI, 0],
        convention="standard",
    ),
    "kuka": dict(
        a=[0] * 7,
        d=[0.34, 0, 0.40, 0, 0.40, 0, 0.126],
        alpha=[-HALF_PI, HALF_PI, HALF_PI, -HALF_PI, -HALF_PI, HALF_PI, 0],
        convention="standard",
    ),
    "lwa4d": dict(
        a=[0] * 7,
        d=[0.3, 0, 0.328, 0, 0.323, 0, 0.0824],
        alpha=[-HALF_PI, HALF_PI, -HALF_PI, HALF_PI, -HALF_PI, HALF_PI, 0],
        convention="standard",
    ),
    "lwa4p": dict(
        a=[0, 0.350, 0, 0, 0, 0],
        d=[0.205, 0, 0, 0.305, 0, 0.075],
        alpha=[-HALF_PI, PI, -HALF_PI, HALF_PI, -HALF_PI, 0],
        convention="standard",
    ),
    "panda": dict(
        a=[0, 0, 0, 0.0825, -0.0825, 0, 0.088],
        d=[0.333, 0, 0.316, 0, 0.384, 0, 0],
        alpha=[0, -HALF_PI, HALF_PI, HALF_PI, -HALF_PI, HALF_PI, HALF_PI],
        convention="modified",
        lower=[-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973],
        upper=[2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
        flange=0.107,
    ),
}
ALIASES = {"iiwa": "kuka", "kuka_iiwa": "kuka", "franka": "panda", "franka_panda": "panda"}


@dataclass(frozen=True, eq=False)
class Robot:
    """A revolute manipulator: kinematic chain (float64) plus joint limits.

    Attributes:
        name: human-readable name (``"panda"``, ``"random-7dof"``, the URDF robot name, ...).
        chain: the kinematics, single chain (no batch dimension), float64.
        lower, upper: joint limits ``(dof,)`` float64, radians.
    """

    name: str
    chain: KinematicChain
    lower: Tensor
    upper: Tensor

    @property
    def dof(self) -> int:
        """Number of revolute joints."""
        return self.chain.dof

    def fk(self, q: Tensor) -> Tensor:
        """End-effector poses ``(..., dof) -> (..., 4, 4)`` in q's dtype."""
        return kin.fk_chain(self.chain, q)

    def frames(self, q: Tensor) -> Tensor:
        """Joint frames and the end-effector frame ``(..., dof+1, 4, 4)`` (see kinematics)."""
        return kin.frames_chain(self.chain, q)

    def jacobian(self, q: Tensor) -> Tensor:
        """Geometric Jacobian ``(..., 6, dof)``: linear then angular velocity, world frame."""
        return kin.jacobian_chain(self.chain, q)

    def sample(
        self, n: int, generator: torch.Generator | None = None, dtype: torch.dtype = torch.float64
    ) -> Tensor:
        """``n`` joint configurations drawn uniformly inside the limits, ``(n, dof)``."""
        u = torch.rand(n, self.dof, generator=generator, dtype=torch.float64)
        return (self.lower + u * (self.upper - self.lower)).to(dtype)

    def clamp(self, q: Tensor) -> Tensor:
        """Project configurations onto the joint limits."""
        return torch.clamp(q, self.lower.to(q), self.upper.to(q))

    def within_limits(self, q: Tensor, tol: float = 1e-9) -> Tensor:
        """Boolean ``(...,)``: every joint of q lies inside its limits (up to ``tol``)."""
        lo, hi = self.lower.to(q), self.upper.to(q)
        return ((q >= lo - tol) & (q <= hi + tol)).all(-1)

    def wrap(self, q: Tensor) -> Tensor:
        """Shift angles by multiples of 2 pi into the limits where that is possible."""
        lo, hi = self.lower.to(q), self.upper.to(q)
        q = torch.where(q < lo, q + 2 * PI * torch.ceil((lo - q) / (2 * PI)), q)
        return torch.where(q > hi, q - 2 * PI * torch.ceil((q - hi) / (2 * PI)), q)

    def __repr__(self) -> str:
        return f"Robot(name={self.name!r}, dof={self.dof})"


# ---------------------------------------------------------------------------------------------
# Construction and validation
# ---------------------------------------------------------------------------------------------
def _vector(value, name: str, length: int | None = None) -> Tensor:
    """A finite float64 vector from a list/array/tensor, or ConfigError naming the argument."""
    try:
        t = torch.as_tensor(
            np.asarray(value, dtype=np.float64)
            if not isinstance(value, Tensor)
            else value.detach().to(torch.float64).cpu()
        )
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a sequence of numbers, got {value!r} ({err})") from None
    if t.ndim != 1:
        raise ConfigError(
            f"{name} must be one-dimensional (one value per joint), got shape {tuple(t.shape)}"
        )
    if length is not None and t.shape[0] != length:
        raise ConfigError(f"{name} has {t.shape[0]} entries but the robot has {length} joints")
    if not torch.isfinite(t).all():
        raise ConfigError(f"{name} contains NaN or inf: {t.tolist()}")
    return t


def _limits(lower, upper, dof: int) -> tuple[Tensor, Tensor]:
    lo = (
        torch.full((dof,), -PI, dtype=torch.float64)
        if lower is None
        else _vector(lower, "lower", dof)
    )
    hi = (
        torch.full((dof,), PI, dtype=torch.float64)
        if upper is None
        else _vector(upper, "upper", dof)
    )
    if (lo > hi).any():
        j = int((lo > hi).nonzero()[0])
        raise ConfigError(f"lower[{j}] = {lo[j]:.4f} exceeds upper[{j}] = {hi[j]:.4f}")
    return lo, hi


def from_dh(
    a: Sequence[float] | Tensor,
    d: Sequence[float] | Tensor,
    alpha: Sequence[float] | Tensor,
    theta: Sequence[float] | Tensor | None = None,
    convention: str = "standard",
    lower: Sequence[float] | Tensor | None = None,
    upper: Sequence[float] | Tensor | None = None,
    *,
    flange: float = 0.0,
    name: str = "dh",
) -> Robot:
    """A robot from a DH table.

    Args:
        a, d, alpha: one entry per joint (metres, radians). For ``convention="modified"`` (Craig)
            entry k holds a_{k-1}, alpha_{k-1} and d_k of row k.
        theta: joint offsets (theta at q = 0); zeros if None.
        convention: "standard" or "modified".
        lower, upper: joint limits; [-pi, pi] if None.
        flange: distance along the last joint axis from the last DH frame to the end-effector.
        name: a name for tables and logs.
    """
    if convention not in kin.CONVENTIONS:
        raise ConfigError(f"convention={convention!r} is not one of {kin.CONVENTIONS}")
    a = _vector(a, "a")
    dof = a.shape[0]
    if dof == 0:
        raise ConfigError("a is empty: a DH table needs at least one joint")
    d, alpha = _vector(d, "d", dof), _vector(alpha, "alpha", dof)
    offset = None if theta is None else _vector(theta, "theta", dof)
    if not math.isfinite(flange):
        raise ConfigError(f"flange must be a finite distance in metres, got {flange}")
    zero = torch.zeros((), dtype=torch.float64)
    tool = kin.translation(zero, zero, torch.tensor(float(flange), dtype=torch.float64))
    chain = kin.chain_from_dh(a, d, alpha, offset, convention, tool)
    lo, hi = _limits(lower, upper, dof)
    return Robot(name, chain, lo, hi)


def names() -> list[str]:
    """Names accepted by :func:`get`."""
    return sorted(_TABLES)


def get(name: str) -> Robot:
    """One of the robots of section 4.7.1: ``ur10``, ``kuka``, ``lwa4d``, ``lwa4p``, ``panda``.

    Limits: the Panda's datasheet limits; [-pi, pi] for the others, as in the authors' data.
    """
    key = ALIASES.get(str(name).lower(), str(name).lower())
    if key not in _TABLES:
        raise ConfigError(
            f"unknown robot {name!r}; choose one of {names()} "
            f"(or build one with robots.from_dh / robots.from_urdf)"
        )
    table = dict(_TABLES[key])
    return from_dh(table.pop("a"), table.pop("d"), table.pop("alpha"), name=key, **table)


# ---------------------------------------------------------------------------------------------
# Algorithm 2: randomised DH robots
# ---------------------------------------------------------------------------------------------
def _torch_generator(rng) -> torch.Generator | None:
    """Accept a torch.Generator, a numpy Generator, an int seed or None."""
    if rng is None or isinstance(rng, torch.Generator):
        return rng
    if isinstance(rng, np.random.Generator):
        return torch.Generator().manual_seed(int(rng.integers(0, 2**62)))
    if isinstance(rng, int | np.integer):
        return torch.Generator().manual_seed(int(rng))
    raise ConfigError(
        f"rng must be a torch.Generator, numpy Generator, int seed or None, got {rng!r}"
    )


def random_dh(
    num: int,
    dof: int,
    rng=None,
    *,
    d_min: float = 0.0,
    d_max: float = 0.5,
    a_min: float = -0.65,
    a_max: float = 0.65,
) -> dict[str, Tensor]:
    """Standard-DH tables of ``num`` random robots by Algorithm 2, vectorised over robots.

    The default ranges contain every commercial robot of the chapter (UR10's |a| <= 0.612,
    KUKA's d = 0.4); the dissertation does not state its values (the authors' code uses
    a in (-0.5, 0.5), d in (0, 0.5), which leaves out the UR10).

    Returns:
        ``{"a", "d", "alpha", "theta"}``, each ``(num, dof)`` float64.
    """
    if int(dof) < 2:
        raise ConfigError(f"dof={dof}: Algorithm 2 needs at least 2 joints")
    if not (d_min <= d_max and a_min <= a_max):
        raise ConfigError(
            f"empty range: d_min={d_min}, d_max={d_max}, a_min={a_min}, a_max={a_max}"
        )
    g = _torch_generator(rng)
    f64 = torch.float64

    def uniform(lo: float, hi: float) -> Tensor:
        return lo + (hi - lo) * torch.rand(num, generator=g, dtype=f64)

    def choice(values: Sequence[float]) -> Tensor:
        idx = torch.randint(len(values), (num,), generator=g)
        return torch.tensor(values, dtype=f64)[idx]

    a = torch.zeros(num, dof, dtype=f64)
    d = torch.zeros(num, dof, dtype=f64)
    alpha = torch.zeros(num, dof, dtype=f64)
    alpha[:, 0] = choice([-HALF_PI, HALF_PI])
    d[:, 0] = uniform(d_min, d_max)
    for k in range(1, dof - 1):
        two_parallel = (alpha[:, k - 1] == 0) & (alpha[:, k - 2] == 0) if k >= 2 else None
        alpha_k = choice([0.0, -HALF_PI, HALF_PI])
        if two_parallel is not None:
            alpha_k = torch.where(two_parallel, choice([-HALF_PI, HALF_PI]), alpha_k)
        alpha[:, k] = alpha_k
        twisted = alpha_k != 0
        d[:, k] = torch.where(twisted, uniform(d_min, d_max), 0.0)
        a[:, k] = torch.where(twisted, 0.0, uniform(a_min, a_max))
    d[:, dof - 1] = uniform(d_min, d_max)
    return {"a": a, "d": d, "alpha": alpha, "theta": torch.zeros_like(a)}


def random(dof: int, rng=None, **ranges: float) -> Robot:
    """One robot drawn by Algorithm 2 (section 4.7.1), joint limits [-pi, pi]."""
    t = random_dh(1, dof, rng, **ranges)
    return from_dh(t["a"][0], t["d"][0], t["alpha"][0], name=f"random-{dof}dof")


def random_chains(num: int, dof: int, rng=None, **ranges: float) -> KinematicChain:
    """A batch ``(num,)`` of random chains (Algorithm 2): data sets with one robot per problem."""
    t = random_dh(num, dof, rng, **ranges)
    return kin.chain_from_dh(t["a"], t["d"], t["alpha"], None, "standard")


def stack(robots: Sequence[Robot]) -> tuple[KinematicChain, Tensor, Tensor, Tensor]:
    """Batch robots (DOF may differ): chain ``(B,)``, lower, upper ``(B, max_dof)``, dof ``(B,)``.

    Padded joints get identity links and limits [0, 0].
    """
    if not robots:
        raise ConfigError("robots is empty: pass at least one Robot")
    chain, dof = kin.stack_chains([r.chain for r in robots])
    lower = torch.zeros(len(robots), chain.dof, dtype=torch.float64)
    upper = torch.zeros_like(lower)
    for i, r in enumerate(robots):
        lower[i, : r.dof], upper[i, : r.dof] = r.lower, r.upper
    return chain, lower, upper, dof


# ---------------------------------------------------------------------------------------------
# URDF
# ---------------------------------------------------------------------------------------------
def _z_to_axis(axis: np.ndarray) -> np.ndarray:
    """A 4x4 rotation whose z column is the unit joint axis (so Rot(axis, q) = R Rz(q) R^T)."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    return T


def from_urdf(path: str | Path, base_link: str, tip_link: str) -> Robot:
    """The revolute chain between two links of a URDF file (parsed with yourdfpy).

    Fixed joints are folded into the link transforms; revolute and continuous joints become
    joints (continuous ones get limits [-pi, pi]); any other joint type is an error.
    """
    import yourdfpy  # the parser is only needed here

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"path={str(path)!r}: no such URDF file")
    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            load_meshes=False,
            build_scene_graph=False,
            load_collision_meshes=False,
            build_collision_scene_graph=False,
        )
    except Exception as err:  # the parser raises many kinds; the user needs the file and cause
        raise ConfigError(f"could not parse URDF {str(path)!r}: {err}") from None
    by_child = {j.child: j for j in urdf.robot.joints}
    links = {link.name for link in urdf.robot.links}
    for arg, link in (("base_link", base_link), ("tip_link", tip_link)):
        if link not in links:
            raise ConfigError(
                f"{arg}={link!r} is not a link of {path.name}; links: {sorted(links)}"
            )
    joints = []
    link = tip_link
    while link != base_link:
        if link not in by_child:
            raise ConfigError(
                f"tip_link={tip_link!r} does not descend from base_link={base_link!r}"
            )
        joint = by_child[link]
        joints.append(joint)
        link = joint.parent
    joints.reverse()

    fixed = np.eye(4)  # accumulated transform since the last joint rotation
    base, link_tf, lower, upper = None, [], [], []
    for joint in joints:
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=np.float64)
        if joint.type == "fixed":
            fixed = fixed @ origin
            continue
        if joint.type not in ("revolute", "continuous"):
            raise ConfigError(
                f"joint {joint.name!r} of {path.name} is {joint.type!r}; only "
                "revolute, continuous and fixed joints are supported"
            )
        axis = np.asarray(joint.axis if joint.axis is not None else [1.0, 0, 0], dtype=np.float64)
        if not np.linalg.norm(axis) > 0:
            raise ConfigError(f"joint {joint.name!r} of {path.name} has a zero axis")
        align = _z_to_axis(axis)
        before = fixed @ origin @ align
        if base is None:
            base = before
        else:
            link_tf.append(before)
        fixed = align.T.copy()
        fixed[:3, 3] = 0
        has_limits = joint.type == "revolute" and joint.limit is not None
        lower.append(
            float(joint.limit.lower) if has_limits and joint.limit.lower is not None else -PI
        )
        upper.append(
            float(joint.limit.upper) if has_limits and joint.limit.upper is not None else PI
        )
    if base is None:
        raise ConfigError(
            f"no revolute joint between {base_link!r} and {tip_link!r} in {path.name}"
        )
    link_tf.append(fixed)
    chain = KinematicChain(torch.from_numpy(base), torch.from_numpy(np.stack(link_tf)))
    lo, hi = _limits(lower, upper, len(lower))
    return Robot(urdf.robot.name or path.stem, chain, lo, hi)
