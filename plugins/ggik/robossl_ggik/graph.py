"""Distance-geometric graphs of revolute robots (dissertation section 4.3.2 and 4.3.3).

A robot with n joints becomes N = 2n + 4 points in the order ``p0, x, y, q0, p1, q1, ..., pn, qn``:
p_i lies on the axis of joint i+1 (p_n is the end-effector), q_i = p_i + z_i one unit along that
axis, and x = p0 + x_0, y = p0 - y_0 complete the base frame. The partial graph (what an IK
problem states) knows the base clique {p0, x, y, q0}, the structure edges p_i-q_i and the four
pairs between {p_(i-1), q_(i-1)} and {p_i, q_i} (fixed by the link geometry), and the positions of
pn, qn from the goal pose, hence every distance between nodes of known position.

Graphs are small and complete, so everything is dense: ``(B, N, N)`` tensors, no edge lists.
Robots of different DOF share a batch through padding (``node_mask``), nodes of robot b are
``0 .. 2 dof_b + 3`` and the end-effector nodes sit at ``2 dof_b + 2`` and ``2 dof_b + 3``.
The networks take a graph as the plain dict of :func:`graph_batch`.

Goal poses are checked once, by the public entry points that take them from a user
(``robossl_ggik.solve``, ``local_solver.solve_local``); the builders here trust them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import torch
from torch import Tensor

from robossl.errors import ConfigError
from robossl_robots import kinematics as kin
from robossl_robots.kinematics import KinematicChain
from robossl_robots.robots import Robot

#: Columns of ``node_type``, the three classes of section 4.3.3: the base coordinate system
#: {p0, x, y, q0}, a general joint or link, the end effector {pn, qn}.
BASE, JOINT, END_EFFECTOR = 0, 1, 2
#: The fields of :class:`DistanceGraph` a network reads; :func:`graph_batch` adds ``dof``.
GRAPH_FIELDS = ("pos", "dist", "known", "anchor", "node_type", "goal", "node_mask")


def num_nodes(dof: int) -> int:
    """Number of graph nodes of an n-joint robot."""
    return 2 * dof + 4


def p_index(i: int) -> int:
    """Node index of p_i."""
    return 0 if i == 0 else 2 * i + 2


def q_index(i: int) -> int:
    """Node index of q_i."""
    return 2 * i + 3


@dataclass(frozen=True)
class DistanceGraph:
    """A batch of distance graphs, dense.

    Attributes:
        pos: ``(B, N, 3)`` node points of the full graph in the base frame (zeros where unknown
            in a partial graph, and on padding).
        dist: ``(B, N, N)`` distances (full graph), or known distances and zeros (partial).
        known: ``(B, N, N)`` bool, the edges of the partial graph (no self edges).
        anchor: ``(B, N)`` bool, nodes whose positions the partial graph knows.
        node_type: ``(B, N, 3)`` one-hot (base, joint/link, end effector) as section 4.3.3;
            zeros on padding. Models trained before this layout read
            :func:`authors_node_type` instead.
        goal: ``(B, 6)`` se(3) log of the end-effector goal, :func:`kinematics.se3_log` order.
        node_mask: ``(B, N)`` bool, real (not padded) nodes.
        dof: ``(B,)`` number of joints of each robot.
    """

    pos: Tensor
    dist: Tensor
    known: Tensor
    anchor: Tensor
    node_type: Tensor
    goal: Tensor
    node_mask: Tensor
    dof: Tensor

    @property
    def num_nodes(self) -> int:
        return self.pos.shape[-2]

    @property
    def batch_size(self) -> int:
        return self.pos.shape[0]

    def partial(self) -> DistanceGraph:
        """The partial graph of the same problems: unknown positions and distances set to 0."""
        pos = torch.where(self.anchor.unsqueeze(-1), self.pos, torch.zeros_like(self.pos))
        dist = torch.where(self.known, self.dist, torch.zeros_like(self.dist))
        return replace(self, pos=pos, dist=dist)


def graph_batch(graph: DistanceGraph | Mapping[str, Tensor]) -> dict[str, Tensor]:
    """A ``DistanceGraph`` (or a mapping of its fields) as a plain dict of tensors.

    Lightning moves dicts of tensors between devices; a frozen dataclass it cannot rebuild.
    """
    if isinstance(graph, Mapping):
        return {k: graph[k] for k in graph}
    return {k: getattr(graph, k) for k in (*GRAPH_FIELDS, "dof")}


# ---------------------------------------------------------------------------------------------
# Masks
# ---------------------------------------------------------------------------------------------
def _structure_mask(max_dof: int, device=None) -> Tensor:
    """Base clique and structure edges of a robot with ``max_dof`` joints, ``(N, N)`` bool."""
    n = num_nodes(max_dof)
    m = torch.zeros(n, n, dtype=torch.bool, device=device)
    base = [0, 1, 2, 3]
    for i in base:
        for j in base:
            m[i, j] = True
    for i in range(max_dof + 1):
        m[p_index(i), q_index(i)] = True
        if i > 0:
            for u in (p_index(i - 1), q_index(i - 1)):
                for v in (p_index(i), q_index(i)):
                    m[u, v] = True
    m = m | m.T
    m.fill_diagonal_(False)
    return m


def _masks(dof: Tensor, max_dof: int) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """node_mask, anchor, known, node_type for robots of DOF ``dof (B,)`` padded to max_dof."""
    n = num_nodes(max_dof)
    idx = torch.arange(n, device=dof.device)
    node_mask = idx < (2 * dof + 4).unsqueeze(-1)
    ee = 2 * dof.unsqueeze(-1) + 2
    anchor = (idx < 4) | (idx == ee) | (idx == ee + 1)
    pair = node_mask.unsqueeze(-1) & node_mask.unsqueeze(-2)
    known = _structure_mask(max_dof, dof.device) | (anchor.unsqueeze(-1) & anchor.unsqueeze(-2))
    known = known & pair & ~torch.eye(n, dtype=torch.bool, device=dof.device)
    base = (idx < 4).expand_as(node_mask)
    end_effector = anchor & ~base
    joint = node_mask & ~anchor
    node_type = torch.stack([base, joint, end_effector], dim=-1).float()
    node_type = node_type * node_mask.unsqueeze(-1)
    return node_mask, anchor, known, node_type


def authors_node_type(node_mask: Tensor) -> Tensor:
    """The authors' release's one-hot ``(B, N, 3)``: x and y "base", every other node "robot".

    Its third class (obstacles) is never set, and p0, q0 and the end effector look like the
    joints. The shipped models and every checkpoint saved before the section 4.3.3 layout of
    ``node_type`` were trained on it, so they read it (``model.node_types=authors``).
    """
    n = node_mask.shape[-1]
    idx = torch.arange(n, device=node_mask.device)
    xy = (idx == 1) | (idx == 2)
    one_hot = torch.stack([xy.expand_as(node_mask), node_mask & ~xy], dim=-1)
    one_hot = torch.cat([one_hot, torch.zeros_like(one_hot[..., :1])], dim=-1)
    return one_hot & node_mask.unsqueeze(-1)


# ---------------------------------------------------------------------------------------------
# Points
# ---------------------------------------------------------------------------------------------
def _as_chain(robot: Robot | KinematicChain, dof: Tensor | None) -> tuple[KinematicChain, Tensor]:
    if isinstance(robot, Robot):
        chain = robot.chain
    elif isinstance(robot, KinematicChain):
        chain = robot
    else:
        raise ConfigError(f"robot must be a Robot or KinematicChain, got {type(robot).__name__}")
    if dof is None:
        dof = torch.full(chain.batch_shape or (1,), chain.dof, dtype=torch.long)
    dof = torch.as_tensor(dof, dtype=torch.long)
    if (dof < 1).any() or (dof > chain.dof).any():
        raise ConfigError(f"dof must lie in [1, {chain.dof}] (the chain's padded DOF), got {dof}")
    return chain, dof


def points_from_frames(frames: Tensor) -> Tensor:
    """Graph node points ``(..., N, 3)`` from joint frames ``(..., dof+1, 4, 4)``."""
    origin = frames[..., :3, 3]
    axis_pt = origin + frames[..., :3, 2]
    base = frames[..., 0, :3, :]
    p0 = base[..., :, 3]
    x = p0 + base[..., :, 0]
    y = p0 - base[..., :, 1]
    joints = torch.stack([origin[..., 1:, :], axis_pt[..., 1:, :]], dim=-2).flatten(-3, -2)
    return torch.cat([torch.stack([p0, x, y, axis_pt[..., 0, :]], dim=-2), joints], dim=-2)


def _pad_nodes(x: Tensor, node_mask: Tensor) -> Tensor:
    while node_mask.ndim < x.ndim:
        node_mask = node_mask.unsqueeze(-1)
    return x * node_mask


def graph_from_config(
    robot: Robot | KinematicChain, q: Tensor, dof: Tensor | None = None
) -> DistanceGraph:
    """Full graphs of configurations ``q (B, dof)`` with the partial graph's masks.

    Args:
        robot: one robot (broadcast over the batch) or a batch of chains ``(B,)``, e.g. from
            :func:`robots.random_chains` or :func:`robots.stack` (then pass its ``dof``).
        q: joint configurations ``(B, dof)``; padded joints (beyond ``dof[b]``) are ignored.
        dof: true DOF of each robot ``(B,)`` when chains are padded; all ``chain.dof`` if None.
    """
    chain, dof = _as_chain(robot, dof)
    if q.ndim != 2:
        raise ConfigError(f"q must have shape (B, dof), got {tuple(q.shape)}")
    B = q.shape[0]
    dof = dof.expand(B) if dof.numel() == 1 else dof
    if dof.shape[0] != B:
        raise ConfigError(f"dof has {dof.shape[0]} entries but q has {B} configurations")
    q = q * (torch.arange(chain.dof) < dof.unsqueeze(-1)).to(q.dtype)  # padded joints at 0
    frames = kin.frames_chain(chain, q)
    pos = points_from_frames(frames)
    node_mask, anchor, known, node_type = _masks(dof, chain.dof)
    pos = _pad_nodes(pos, node_mask)
    dist = _pad_nodes(torch.cdist(pos, pos), node_mask.unsqueeze(-1) & node_mask.unsqueeze(-2))
    goal = kin.se3_log(frames[..., -1, :, :])
    return DistanceGraph(pos, dist, known, anchor, node_type.to(q.dtype), goal, node_mask, dof)


def partial_graph(
    robot: Robot | KinematicChain, goal_T: Tensor, dof: Tensor | None = None
) -> DistanceGraph:
    """What inference sees for goals ``(B, 4, 4)``: anchors, structure distances, no angles.

    Structure distances do not depend on q, so they are read off the zero configuration; the
    distances among anchors come from the base points and the goal's pn, qn. ``goal_T`` must
    hold rigid transforms (see the module docstring: the caller has checked them).
    """
    if goal_T.ndim != 3:
        raise ConfigError(f"goal_T must have shape (B, 4, 4), got {tuple(goal_T.shape)}")
    chain, dof = _as_chain(robot, dof)
    B = goal_T.shape[0]
    dof = dof.expand(B) if dof.numel() == 1 else dof
    zero = torch.zeros(B, chain.dof, dtype=goal_T.dtype)
    full = graph_from_config(chain, zero, dof)
    ee = (2 * dof + 2).view(B, 1, 1).expand(B, 1, 3)
    pn = goal_T[:, :3, 3].unsqueeze(1)
    pos = full.pos.scatter(1, ee, pn).scatter(1, ee + 1, pn + goal_T[:, :3, 2].unsqueeze(1))
    pos = torch.where(full.anchor.unsqueeze(-1), pos, torch.zeros_like(pos))
    anchor_pair = full.anchor.unsqueeze(-1) & full.anchor.unsqueeze(-2)
    dist = torch.where(anchor_pair, torch.cdist(pos, pos), full.dist)
    dist = torch.where(full.known, dist, torch.zeros_like(dist))
    return replace(full, pos=pos, dist=dist, goal=kin.se3_log(goal_T))


# ---------------------------------------------------------------------------------------------
# Points -> joint angles, distances -> points
# ---------------------------------------------------------------------------------------------
def _frame_from_base_points(pos: Tensor) -> Tensor:
    """Rigid frame ``(B, 4, 4)`` at p0 with axes from x, -y and q0 (Gram-Schmidt from z)."""
    p0, x, q0 = pos[:, 0], pos[:, 1], pos[:, 3]
    z = torch.nn.functional.normalize(q0 - p0, dim=-1)
    xa = x - p0
    xa = xa - (xa * z).sum(-1, keepdim=True) * z
    xa = torch.nn.functional.normalize(xa, dim=-1)
    ya = torch.linalg.cross(z, xa, dim=-1)
    T = torch.zeros(pos.shape[0], 4, 4, dtype=pos.dtype, device=pos.device)
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = xa, ya, z, p0
    T[:, 3, 3] = 1
    return T


def _cross2(u: Tensor, v: Tensor) -> Tensor:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _dot2(u: Tensor, v: Tensor) -> Tensor:
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


def joint_angles_from_points(
    pos: Tensor,
    robot: Robot | KinematicChain,
    goal: Tensor | None = None,
    dof: Tensor | None = None,
) -> Tensor:
    """Recover joint angles ``(B, dof)`` from graph node points ``(B, N, 3)``, batched.

    The base frame is read from p0, x, y, q0 (so any rigid motion of the points is undone;
    mirrored points must be aligned first, see :func:`align_points`). Then joint by joint: the
    points p_k, q_k, expressed in the (already recovered) frame of joint k, are rotated about
    its axis from their zero-configuration place; the angle is the least-squares planar
    rotation ``atan2(sum u0 x u, sum u0 . u)``. When the last link lies on the last axis (p_n,
    q_n do not move with q_n), the goal's x and y axes fix the last angle (pass ``goal``);
    without a goal that angle is 0.

    Args:
        pos: node points in the order of this module.
        robot: a Robot (angles are wrapped into its limits where possible) or chains ``(B,)``.
        goal: optional end-effector goals ``(B, 4, 4)`` in the world frame.
        dof: true DOF per robot for padded chains.
    """
    chain, dof = _as_chain(robot, dof)
    B = pos.shape[0]
    if pos.ndim != 3 or pos.shape[-1] != 3 or pos.shape[1] < num_nodes(chain.dof):
        raise ConfigError(
            f"pos must have shape (B, {num_nodes(chain.dof)}, 3), got {tuple(pos.shape)}"
        )
    if not torch.isfinite(pos).all():
        raise ConfigError("pos contains NaN or inf; cannot recover joint angles")
    dof = dof.expand(B) if dof.numel() == 1 else dof
    chain = chain.to(pos.dtype, pos.device)
    base = chain.base.expand(B, 4, 4) if not chain.batch_shape else chain.base
    links = chain.links.expand(B, *chain.links.shape[-3:]) if not chain.batch_shape else chain.links
    # points in the world frame the chain is expressed in
    to_world = base @ kin.rigid_inverse(_frame_from_base_points(pos))
    pts = (to_world[:, None, :3, :3] @ pos.unsqueeze(-1)).squeeze(-1) + to_world[:, None, :3, 3]
    if goal is not None:
        goal = goal.to(pos.dtype).expand(B, 4, 4)
    J = base
    angles = []
    for k in range(chain.dof):
        J_inv = kin.rigid_inverse(J)
        link = links[:, k]
        local = J_inv[:, None, :3, :3] @ pts[:, [p_index(k + 1), q_index(k + 1)], :, None]
        local = local.squeeze(-1) + J_inv[:, None, :3, 3]  # (B, 2, 3)
        ref = torch.stack([link[:, :3, 3], link[:, :3, 3] + link[:, :3, 2]], 1)  # zero config
        cross = _cross2(ref, local).sum(-1)
        dot = _dot2(ref, local).sum(-1)
        if goal is not None:
            last = (k + 1 == dof).to(pos.dtype)
            g_local = J_inv[:, None, :3, :3] @ goal[:, None, :3, :3]  # (B, 1, 3, 3)
            axes_now = g_local[:, 0].transpose(-1, -2)[:, :2]  # x, y columns
            axes_ref = link[:, :3, :3].transpose(-1, -2)[:, :2]
            cross = cross + last * _cross2(axes_ref, axes_now).sum(-1)
            dot = dot + last * _dot2(axes_ref, axes_now).sum(-1)
        theta = torch.atan2(cross, dot) * (k < dof).to(pos.dtype)
        angles.append(theta)
        J = kin._right_rot_z(J, theta) @ link
    q = torch.stack(angles, -1)
    return robot.wrap(q) if isinstance(robot, Robot) else q


def points_from_distances(dist: Tensor, dim: int = 3) -> Tensor:
    """Classical multidimensional scaling: points ``(B, N, dim)`` from distances ``(B, N, N)``.

    The points are centred and unique only up to a rotation or reflection; align them with
    :func:`align_points` before recovering joint angles. Pad with zero rows/columns and call
    on one DOF at a time (padding shifts the centroid).
    """
    n = dist.shape[-1]
    J = torch.eye(n, dtype=dist.dtype, device=dist.device) - 1.0 / n
    G = -0.5 * J @ (dist**2) @ J
    evals, evecs = torch.linalg.eigh(G)
    top = evals[..., -dim:].clamp_min(0).sqrt()
    return evecs[..., -dim:] * top.unsqueeze(-2)


def align_points(
    points: Tensor, target: Tensor, mask: Tensor | None = None, allow_reflection: bool = True
) -> Tensor:
    """Rigidly move ``points (B, N, 3)`` onto ``target`` using the nodes in ``mask (B, N)``.

    Orthogonal Procrustes (Kabsch); with ``allow_reflection`` the best orthogonal map is used,
    which undoes the mirror ambiguity of :func:`points_from_distances`.
    """
    if mask is None:
        mask = torch.ones(points.shape[:2], dtype=torch.bool, device=points.device)
    w = mask.to(points.dtype).unsqueeze(-1)
    count = w.sum(1, keepdim=True).clamp_min(1)
    mu_p = (points * w).sum(1, keepdim=True) / count
    mu_t = (target * w).sum(1, keepdim=True) / count
    H = ((points - mu_p) * w).transpose(1, 2) @ ((target - mu_t) * w)
    U, _, Vh = torch.linalg.svd(H)
    if not allow_reflection:
        sign = torch.sign(torch.linalg.det(Vh.transpose(1, 2) @ U.transpose(1, 2)))
        Vh = Vh.clone()
        Vh[:, -1] = Vh[:, -1] * sign.unsqueeze(-1)
    R = Vh.transpose(1, 2) @ U.transpose(1, 2)
    return (points - mu_p) @ R.transpose(1, 2) + mu_t
