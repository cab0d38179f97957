"""Forward kinematics, Jacobians and SE(3) errors of revolute chains (dissertation section 4.3.1).

Every revolute chain, whether it comes from a standard or modified DH table or from a URDF, is
stored in one form: fixed rigid transforms between rotations about the local z-axis,

    T_ee(q) = base · Rz(q_1) · links[0] · Rz(q_2) · links[1] · ... · Rz(q_n) · links[n-1].

One form means one batched FK, one Jacobian and one joint-angle recovery for every robot, and a
batch of *different* robots of the same DOF is just a batch of these tensors. Joint offsets
(DH theta) are folded into the fixed transforms, so ``q`` is always the joint variable.

All functions take leading batch dimensions and broadcast the chain against ``q``; loops run over
joints only, never over batch elements.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from torch import Tensor

from robossl.errors import ConfigError

Convention = Literal["standard", "modified"]
CONVENTIONS = ("standard", "modified")


@dataclass(frozen=True)
class KinematicChain:
    """A (batch of) revolute chain(s) as fixed transforms between joint rotations.

    Attributes:
        base: ``(*B, 4, 4)`` transform from the world to the frame of joint 1, before its rotation.
        links: ``(*B, dof, 4, 4)``; ``links[k]`` follows the rotation of joint k+1. The last one
            ends at the end-effector (tool/flange included).
    """

    base: Tensor
    links: Tensor

    @property
    def dof(self) -> int:
        """Number of revolute joints."""
        return self.links.shape[-3]

    @property
    def batch_shape(self) -> torch.Size:
        """Leading batch dimensions (empty for a single robot)."""
        return self.base.shape[:-2]

    @property
    def dtype(self) -> torch.dtype:
        return self.base.dtype

    def to(self, dtype: torch.dtype | None = None, device: torch.device | str | None = None):
        """The same chain in another dtype / on another device."""
        return KinematicChain(
            self.base.to(device=device, dtype=dtype), self.links.to(device=device, dtype=dtype)
        )

    def expand(self, *batch_shape: int) -> KinematicChain:
        """Broadcast a chain to the given batch shape (views, no copies)."""
        shape = tuple(batch_shape)
        return KinematicChain(
            self.base.expand(*shape, 4, 4), self.links.expand(*shape, self.dof, 4, 4)
        )

    def __getitem__(self, index) -> KinematicChain:
        """Index the batch dimensions (``chain[3]``, ``chain[mask]``)."""
        if not self.batch_shape:
            raise IndexError("a single chain has no batch dimension to index")
        return KinematicChain(self.base[index], self.links[index])


# ---------------------------------------------------------------------------------------------
# Elementary transforms
# ---------------------------------------------------------------------------------------------
def rot_x(angle: Tensor) -> Tensor:
    """Homogeneous rotation about x, ``(...,)`` -> ``(..., 4, 4)``."""
    c, s = torch.cos(angle), torch.sin(angle)
    o, z = torch.ones_like(angle), torch.zeros_like(angle)
    rows = [[o, z, z, z], [z, c, -s, z], [z, s, c, z], [z, z, z, o]]
    return torch.stack([torch.stack(r, -1) for r in rows], -2)


def rot_z(angle: Tensor) -> Tensor:
    """Homogeneous rotation about z, ``(...,)`` -> ``(..., 4, 4)``."""
    c, s = torch.cos(angle), torch.sin(angle)
    o, z = torch.ones_like(angle), torch.zeros_like(angle)
    rows = [[c, -s, z, z], [s, c, z, z], [z, z, o, z], [z, z, z, o]]
    return torch.stack([torch.stack(r, -1) for r in rows], -2)


def translation(x: Tensor, y: Tensor, z: Tensor) -> Tensor:
    """Homogeneous translation, three ``(...,)`` tensors -> ``(..., 4, 4)``."""
    x, y, z = torch.broadcast_tensors(x, y, z)
    T = torch.eye(4, dtype=x.dtype, device=x.device).expand(*x.shape, 4, 4).clone()
    T[..., 0, 3], T[..., 1, 3], T[..., 2, 3] = x, y, z
    return T


def _right_rot_z(T: Tensor, angle: Tensor) -> Tensor:
    """``T @ Rz(angle)`` without a matmul: only the first two columns mix."""
    c, s = torch.cos(angle).unsqueeze(-1), torch.sin(angle).unsqueeze(-1)
    T = T.expand(*torch.broadcast_shapes(T.shape[:-2], angle.shape), 4, 4)
    c0, c1 = T[..., :, 0], T[..., :, 1]
    return torch.stack([c * c0 + s * c1, c * c1 - s * c0, T[..., :, 2], T[..., :, 3]], dim=-1)


def rigid_inverse(T: Tensor) -> Tensor:
    """Inverse of rigid transforms ``(..., 4, 4)`` (transpose the rotation, no general inverse)."""
    R_t = T[..., :3, :3].transpose(-1, -2)
    out = torch.zeros_like(T)
    out[..., :3, :3] = R_t
    out[..., :3, 3] = -(R_t @ T[..., :3, 3:4]).squeeze(-1)
    out[..., 3, 3] = 1
    return out


# ---------------------------------------------------------------------------------------------
# DH tables -> chains
# ---------------------------------------------------------------------------------------------
def dh_transform(
    a: Tensor, d: Tensor, alpha: Tensor, theta: Tensor, convention: Convention = "standard"
) -> Tensor:
    """One DH link transform (broadcast over leading dims).

    Standard (Denavit-Hartenberg): ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``.
    Modified (Craig): ``Rx(alpha) Tx(a) Rz(theta) Tz(d)`` where a, alpha are those of the
    previous link (Craig's row i holds a_{i-1}, alpha_{i-1}, d_i, theta_i).
    """
    a, d, alpha, theta = torch.broadcast_tensors(a, d, alpha, theta)
    zero = torch.zeros_like(a)
    if convention == "standard":
        return rot_z(theta) @ translation(a, zero, d) @ rot_x(alpha)
    if convention == "modified":
        return rot_x(alpha) @ translation(a, zero, zero) @ rot_z(theta) @ translation(zero, zero, d)
    raise ConfigError(f"convention={convention!r} is not one of {CONVENTIONS}")


def chain_from_dh(
    a: Tensor,
    d: Tensor,
    alpha: Tensor,
    theta_offset: Tensor | None = None,
    convention: Convention = "standard",
    tool: Tensor | None = None,
) -> KinematicChain:
    """Convert DH parameters ``(*B, dof)`` into the chain form of this module.

    Args:
        a, d, alpha: DH parameters, metres and radians, shape ``(*B, dof)``.
        theta_offset: joint angle offsets (DH theta at q = 0); zeros if None.
        convention: "standard" (frame i on the axis of joint i+1) or "modified" (Craig).
        tool: optional ``(*B, 4, 4)`` fixed transform after the last DH frame (e.g. a flange).

    Returns:
        A chain with ``base (*B, 4, 4)`` and ``links (*B, dof, 4, 4)``. For the modified
        convention the translation d_k is put after the rotation of joint k, so the frame of
        joint k sits where the common normal of the previous link meets its axis (for the Panda,
        joint 1's frame is the base origin, as the distance graph's base points assume).
    """
    if convention not in CONVENTIONS:
        raise ConfigError(f"convention={convention!r} is not one of {CONVENTIONS}")
    a, d, alpha = torch.broadcast_tensors(a, d, alpha)
    offset = (
        torch.zeros_like(a) if theta_offset is None else torch.broadcast_to(theta_offset, a.shape)
    )
    zero = torch.zeros_like(a)
    if convention == "standard":
        # T_0^k = T_0^{k-1} Rz(q_k + off_k) Tz(d_k) Tx(a_k) Rx(alpha_k)
        base = rot_z(offset[..., 0])
        fixed = translation(a, zero, d) @ rot_x(alpha)  # (*B, dof, 4, 4)
        next_offset = torch.cat([offset[..., 1:], zero[..., :1]], dim=-1)
        links = fixed @ rot_z(next_offset)
    else:
        # T_0^k = T_0^{k-1} Rx(alpha_k) Tx(a_k) Rz(q_k + off_k) Tz(d_k)   (Craig's row k)
        pre = rot_x(alpha) @ translation(a, zero, zero) @ rot_z(offset)  # before joint k
        base = pre[..., 0, :, :]
        post = translation(zero, zero, d)  # after joint k
        eye = torch.eye(4, dtype=a.dtype, device=a.device).expand_as(pre[..., :1, :, :])
        links = post @ torch.cat([pre[..., 1:, :, :], eye], dim=-3)
    if tool is not None:
        links = torch.cat([links[..., :-1, :, :], links[..., -1:, :, :] @ tool.unsqueeze(-3)], -3)
    return KinematicChain(base, links)


def stack_chains(chains: list[KinematicChain]) -> tuple[KinematicChain, Tensor]:
    """Stack single chains of possibly different DOF into one batch, padding with identities.

    Padded joints have identity links, so FK with q = 0 there leaves the end-effector in place
    and the recovered angles of padded joints are 0.

    Returns:
        The batched chain ``(B,)`` of the largest DOF and the true ``dof`` of each, ``(B,)``.
    """
    if not chains:
        raise ConfigError("chains is empty: pass at least one KinematicChain")
    max_dof = max(c.dof for c in chains)
    ref = chains[0]
    eye = torch.eye(4, dtype=ref.dtype, device=ref.base.device)
    links = []
    for c in chains:
        pad = eye.expand(max_dof - c.dof, 4, 4)
        links.append(torch.cat([c.links.to(ref.dtype), pad], dim=0))
    base = torch.stack([c.base.to(ref.dtype) for c in chains])
    dof = torch.tensor([c.dof for c in chains], dtype=torch.long)
    return KinematicChain(base, torch.stack(links)), dof


# ---------------------------------------------------------------------------------------------
# FK and Jacobian
# ---------------------------------------------------------------------------------------------
def _check_q(chain: KinematicChain, q: Tensor) -> None:
    if not isinstance(q, Tensor):
        raise ConfigError(f"q must be a torch.Tensor of shape (..., {chain.dof}), got {type(q)}")
    if q.shape[-1:] != (chain.dof,):
        raise ConfigError(
            f"q has shape {tuple(q.shape)}; its last dimension must be dof={chain.dof}"
        )


def _coefficients(M: Tensor) -> list[list]:
    """Entries of a fixed (3, 4) block: Python floats for one chain (zero entries are skipped),
    ``(N,)`` tensors for a flattened batch of chains."""
    if M.ndim == 2:
        return M[:3].tolist()
    return [[M[:, i, j] for j in range(4)] for i in range(3)]


def _times(col: Tensor, c) -> Tensor | None:
    if isinstance(c, float):
        return None if c == 0.0 else (col if c == 1.0 else (-col if c == -1.0 else col * c))
    return col * c


def _apply_fixed(cols: list[Tensor], coef: list[list]) -> list[Tensor]:
    """Columns of ``T @ M`` from the columns ``(3, N)`` of T and the coefficients of M."""
    out = []
    for j in range(4):
        acc = cols[3] if j == 3 else None
        for i in range(3):
            term = _times(cols[i], coef[i][j])
            if term is not None:
                acc = term if acc is None else acc + term
        out.append(torch.zeros_like(cols[0]) if acc is None else acc)
    return out


def _walk(chain: KinematicChain, q: Tensor, keep: bool) -> tuple[Tensor, tuple[int, ...]]:
    """Run the chain on q with T held as four ``(3, N)`` columns, the batch innermost.

    Rotating about z mixes two columns and a fixed link is a few scaled adds (zero entries of
    DH links skipped), so FK is O(dof) contiguous vectorised kernels, no tiny batched matmuls.

    Returns:
        ``(F, 3, 4, N)`` top rows of the frames (F = dof + 1 if ``keep`` else 1) and the batch
        shape that N flattens.
    """
    _check_q(chain, q)
    chain = chain.to(q.dtype, q.device)
    shape = tuple(torch.broadcast_shapes(chain.batch_shape, q.shape[:-1]))
    qt = q.expand(*shape, chain.dof).reshape(-1, chain.dof).T
    n = qt.shape[1]
    if chain.batch_shape:
        base = chain.base.expand(*shape, 4, 4).reshape(n, 4, 4)
        links = chain.links.expand(*shape, chain.dof, 4, 4).reshape(n, chain.dof, 4, 4)
        cols = [base[:, :3, j].T for j in range(4)]
    else:
        links = chain.links
        cols = [chain.base[:3, j].unsqueeze(-1).expand(3, n) for j in range(4)]
    c, s = torch.cos(qt), torch.sin(qt)
    frames = [cols] if keep else []
    for k in range(chain.dof):
        cols = [cols[0] * c[k] + cols[1] * s[k], cols[1] * c[k] - cols[0] * s[k], cols[2], cols[3]]
        link = links[k] if not chain.batch_shape else links[:, k]
        cols = _apply_fixed(cols, _coefficients(link))
        if keep:
            frames.append(cols)
    if not keep:
        frames = [cols]
    return torch.stack([torch.stack(f, dim=1) for f in frames]), shape


def _homogeneous(top: Tensor, shape: tuple[int, ...], keep_frames: bool) -> Tensor:
    """``(F, 3, 4, N)`` -> ``(*shape, [F,] 4, 4)``."""
    top = top.permute(3, 0, 1, 2)  # (N, F, 3, 4)
    bottom = torch.zeros_like(top[..., :1, :])
    bottom[..., 0, 3] = 1
    T = torch.cat([top, bottom], dim=-2)
    return T.reshape(*shape, -1, 4, 4) if keep_frames else T.reshape(*shape, 4, 4)


def frames_chain(chain: KinematicChain, q: Tensor) -> Tensor:
    """Joint frames and end-effector frame, ``(..., dof) -> (..., dof+1, 4, 4)``.

    Frame i < dof is the frame of joint i+1 before its rotation: z along that joint's axis,
    origin on it (standard DH: T_0^i). Frame dof is the end-effector (equals :func:`fk_chain`).
    """
    top, shape = _walk(chain, q, keep=True)
    return _homogeneous(top, shape, keep_frames=True)


def fk_chain(chain: KinematicChain, q: Tensor) -> Tensor:
    """End-effector poses, ``(..., dof) -> (..., 4, 4)`` in q's dtype."""
    top, shape = _walk(chain, q, keep=False)
    return _homogeneous(top, shape, keep_frames=False)


def fk_dh(
    a: Tensor,
    d: Tensor,
    alpha: Tensor,
    theta_offset: Tensor | None,
    q: Tensor,
    convention: Convention = "standard",
    tool: Tensor | None = None,
) -> Tensor:
    """Batched FK straight from DH parameters (all with leading batch dims), ``-> (..., 4, 4)``."""
    chain = chain_from_dh(
        a.to(q.dtype),
        d.to(q.dtype),
        alpha.to(q.dtype),
        None if theta_offset is None else theta_offset.to(q.dtype),
        convention,
        None if tool is None else tool.to(q.dtype),
    )
    return fk_chain(chain, q)


def jacobian_from_frames(frames: Tensor) -> Tensor:
    """Geometric Jacobian ``(..., 6, dof)`` from :func:`frames_chain` output.

    Rows 0-2: linear velocity of the end-effector origin, rows 3-5: angular velocity, both in
    the world (base) frame: column k = [z_k x (p_ee - o_k); z_k].
    """
    z = frames[..., :-1, :3, 2]
    o = frames[..., :-1, :3, 3]
    p = frames[..., -1:, :3, 3]
    lin = torch.linalg.cross(z, p - o, dim=-1)
    return torch.cat([lin, z], dim=-1).transpose(-1, -2)


def jacobian_chain(chain: KinematicChain, q: Tensor) -> Tensor:
    """Geometric Jacobian ``(..., 6, dof)`` (linear; angular, world frame) at q."""
    return jacobian_from_frames(frames_chain(chain, q))


# ---------------------------------------------------------------------------------------------
# SO(3) / SE(3)
# ---------------------------------------------------------------------------------------------
def skew(w: Tensor) -> Tensor:
    """``(..., 3) -> (..., 3, 3)`` cross-product matrix."""
    x, y, z = w.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack(
        [torch.stack([o, -z, y], -1), torch.stack([z, o, -x], -1), torch.stack([-y, x, o], -1)], -2
    )


def quaternion_from_matrix(R: Tensor) -> Tensor:
    """Unit quaternions ``(..., 4)`` as (w, x, y, z) with w >= 0, robust at every angle.

    Each row of the symmetric matrix K below is 4 q_i q; the row with the largest diagonal entry
    is divided by its square root, so no branch ever divides by a small number.
    """
    r = R[..., :3, :3]
    r00, r01, r02 = r[..., 0, 0], r[..., 0, 1], r[..., 0, 2]
    r10, r11, r12 = r[..., 1, 0], r[..., 1, 1], r[..., 1, 2]
    r20, r21, r22 = r[..., 2, 0], r[..., 2, 1], r[..., 2, 2]
    K = torch.stack(
        [
            torch.stack([1 + r00 + r11 + r22, r21 - r12, r02 - r20, r10 - r01], -1),
            torch.stack([r21 - r12, 1 + r00 - r11 - r22, r01 + r10, r02 + r20], -1),
            torch.stack([r02 - r20, r01 + r10, 1 - r00 + r11 - r22, r12 + r21], -1),
            torch.stack([r10 - r01, r02 + r20, r12 + r21, 1 - r00 - r11 + r22], -1),
        ],
        -2,
    )
    diag = torch.diagonal(K, dim1=-2, dim2=-1)
    best = diag.argmax(-1, keepdim=True)
    row = torch.gather(K, -2, best.unsqueeze(-1).expand(*best.shape, 4)).squeeze(-2)
    quat = row / torch.linalg.vector_norm(row, dim=-1, keepdim=True).clamp_min(1e-30)
    return torch.where(quat[..., :1] < 0, -quat, quat)


def so3_log(R: Tensor) -> Tensor:
    """Rotation vectors ``(..., 3)`` of rotation matrices ``(..., 3, 3)``; angle in [0, pi]."""
    quat = quaternion_from_matrix(R)
    w, v = quat[..., :1], quat[..., 1:]
    n = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
    small = n < 1e-7
    scale = torch.where(
        small,
        2.0 / w.clamp_min(1e-30),
        2.0 * torch.atan2(n, w) / torch.where(small, torch.ones_like(n), n),
    )
    return v * scale


def so3_exp(w: Tensor) -> Tensor:
    """Rodrigues' formula, ``(..., 3) -> (..., 3, 3)``."""
    theta = torch.linalg.vector_norm(w, dim=-1, keepdim=True).unsqueeze(-1)
    K = skew(w)
    small = theta < 1e-6
    safe = torch.where(small, torch.ones_like(theta), theta)
    a = torch.where(small, 1 - theta**2 / 6, torch.sin(safe) / safe)
    b = torch.where(small, 0.5 - theta**2 / 24, (1 - torch.cos(safe)) / safe**2)
    eye = torch.eye(3, dtype=w.dtype, device=w.device)
    return eye + a * K + b * (K @ K)


def se3_log(T: Tensor) -> Tensor:
    """Twist coordinates ``(..., 6)`` = (rho, phi) of poses ``(..., 4, 4)``: T = exp([rho; phi]^).

    phi = log(R) (axis-angle), rho = V(phi)^-1 t with V the left Jacobian of SO(3). Used as the
    goal feature of the distance graph and for the pose error of Algorithm 1.
    """
    phi = so3_log(T[..., :3, :3])
    t = T[..., :3, 3:4]
    theta = torch.linalg.vector_norm(phi, dim=-1, keepdim=True).unsqueeze(-1)
    K = skew(phi)
    small = theta < 1e-4
    safe = torch.where(small, torch.ones_like(theta), theta)
    half = safe / 2
    coef = torch.where(
        small,
        1.0 / 12 + theta**2 / 720,
        (1 - half * torch.cos(half) / torch.sin(half).clamp_min(1e-30)) / safe**2,
    )
    eye = torch.eye(3, dtype=T.dtype, device=T.device)
    V_inv = eye - 0.5 * K + coef * (K @ K)
    rho = (V_inv @ t).squeeze(-1)
    return torch.cat([rho, phi], dim=-1)


def se3_exp(xi: Tensor) -> Tensor:
    """Inverse of :func:`se3_log`, ``(..., 6) -> (..., 4, 4)``."""
    rho, phi = xi[..., :3], xi[..., 3:]
    R = so3_exp(phi)
    theta = torch.linalg.vector_norm(phi, dim=-1, keepdim=True).unsqueeze(-1)
    K = skew(phi)
    small = theta < 1e-4
    safe = torch.where(small, torch.ones_like(theta), theta)
    b = torch.where(small, 0.5 - theta**2 / 24, (1 - torch.cos(safe)) / safe**2)
    c = torch.where(small, 1.0 / 6 - theta**2 / 120, (safe - torch.sin(safe)) / safe**3)
    eye = torch.eye(3, dtype=xi.dtype, device=xi.device)
    V = eye + b * K + c * (K @ K)
    T = torch.zeros(*xi.shape[:-1], 4, 4, dtype=xi.dtype, device=xi.device)
    T[..., :3, :3] = R
    T[..., :3, 3] = (V @ rho.unsqueeze(-1)).squeeze(-1)
    T[..., 3, 3] = 1
    return T


def rotation_angle(R: Tensor) -> Tensor:
    """Angle of rotation matrices ``(..., 3, 3)`` in [0, pi], accurate near 0 and near pi."""
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    s = torch.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )
    return torch.atan2(0.5 * torch.linalg.vector_norm(s, dim=-1), 0.5 * (tr - 1))


def pose_error(T: Tensor, T_goal: Tensor) -> tuple[Tensor, Tensor]:
    """Position error |t - t_goal| (metres) and rotation error |log(R^T R_goal)| (radians)."""
    pos = torch.linalg.vector_norm(T[..., :3, 3] - T_goal[..., :3, 3], dim=-1)
    rot = rotation_angle(T[..., :3, :3].transpose(-1, -2) @ T_goal[..., :3, :3])
    return pos, rot


def check_poses(T: Tensor, name: str = "goals", atol: float = 1e-3) -> None:
    """Raise ConfigError naming ``name`` unless T holds finite rigid transforms ``(..., 4, 4)``.

    The tolerance accepts float32 FK output and rejects scaled, sheared or mirrored matrices.
    """
    if not isinstance(T, Tensor):
        raise ConfigError(f"{name} must be a torch.Tensor of shape (..., 4, 4), got {type(T)}")
    if T.shape[-2:] != (4, 4):
        raise ConfigError(f"{name} has shape {tuple(T.shape)}; expected (..., 4, 4) poses")
    if not torch.isfinite(T).all():
        bad = (~torch.isfinite(T)).flatten(-2).any(-1).nonzero()
        raise ConfigError(f"{name} contains NaN or inf (first at index {bad[0].tolist()})")
    R = T[..., :3, :3].double()
    eye = torch.eye(3, dtype=R.dtype, device=R.device)
    ortho = (R.transpose(-1, -2) @ R - eye).abs().flatten(-2).amax(-1)
    det = torch.linalg.det(R)
    bottom = (T[..., 3, :].double() - torch.tensor([0, 0, 0, 1.0], dtype=R.dtype)).abs().amax(-1)
    bad = (ortho > atol) | (det < 0) | (bottom > atol)
    if bad.any():
        i = bad.nonzero()[0].tolist()
        raise ConfigError(
            f"{name} must be rigid transforms (orthonormal rotation with det +1, last row "
            f"[0, 0, 0, 1]); {name}{i} is not (|R^T R - I| = {ortho[tuple(i)]:.2e}, "
            f"det = {det[tuple(i)]:.3f})"
        )
