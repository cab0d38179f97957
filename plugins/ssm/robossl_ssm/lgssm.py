"""Batched Kalman filter and Rauch-Tung-Striebel smoother for the LGSSM of section 3.4.

The structured SLV model (eqs. 3.7-3.9) needs exact inference of ``p(z | a, u)`` inside every
training step, so this module runs many sequences at once (batch first, a loop over time only)
and stays differentiable. It is written for numerical safety rather than brevity, because a
covariance that loses positive definiteness crashes ``MultivariateNormal`` mid-training:

- gains come from Cholesky solves, never explicit inverses;
- the measurement update uses the Joseph form, the smoother its PSD-by-construction analogue;
- every covariance is symmetrised after each step and a small jitter keeps solves well posed;
- a missing measurement (an occluded, blank or NaN frame, or ``mask`` false) skips the update,
  and non-finite values at those steps never reach the arithmetic, so gradients stay finite.

Time convention (issue 4): ``A[:, t]``/``B[:, t]`` map ``z_t`` to ``z_{t+1}`` with ``u_t``;
``mu0``/``P0`` are the prior of ``z_0`` before its measurement ``y_0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = ["FilterSmoothResult", "default_jitter", "filter_smooth", "matvec"]

#: Default relative jitter in units of the dtype's machine epsilon: about 1e-6 in float32
#: (what keeps long float32 sequences positive definite) and 2e-15 in float64, where a fixed
#: 1e-6 would bias the moments by ~1e-5 relative for no gain in robustness.
JITTER_EPS = 8.0


def default_jitter(dtype: torch.dtype) -> float:
    """The relative jitter :func:`filter_smooth` uses for ``dtype`` unless told otherwise."""
    return JITTER_EPS * torch.finfo(dtype).eps


def matvec(M: Tensor, v: Tensor) -> Tensor:
    """Batched matrix-vector product ``M v`` for ``M (..., a, b)`` and ``v (..., b)``."""
    return (M @ v.unsqueeze(-1)).squeeze(-1)


@dataclass(frozen=True)
class FilterSmoothResult:
    """Posterior moments of every step of a batch of sequences.

    Attributes:
        filtered_mean: ``(N, T, n)`` mean of ``p(z_t | y_{<=t}, u_{<t})``.
        filtered_cov: ``(N, T, n, n)`` its covariance.
        smoothed_mean: ``(N, T, n)`` mean of ``p(z_t | y_{1:T}, u_{1:T})``.
        smoothed_cov: ``(N, T, n, n)`` its covariance.
        predicted_mean: ``(N, T, n)`` mean of the one-step prior ``p(z_t | y_{<t}, u_{<t})``
            (``mu0`` at step 0).
        predicted_cov: ``(N, T, n, n)`` its covariance (``P0`` at step 0).
        smoother_gain: ``(N, T-1, n, n)`` RTS gains ``J_t``; with ``A`` and ``Q`` they define the
            backward conditionals used by :meth:`sample`.
        log_likelihood: ``(N,)`` ``log p(y_{1:T} | u)`` summed over the observed steps.
    """

    filtered_mean: Tensor
    filtered_cov: Tensor
    smoothed_mean: Tensor
    smoothed_cov: Tensor
    predicted_mean: Tensor
    predicted_cov: Tensor
    smoother_gain: Tensor
    log_likelihood: Tensor
    _backward_cov: Tensor  # (N, T-1, n, n) covariance of p(z_t | z_{t+1}, y_{<=t})

    def sample(self, num_samples: int | None = None, generator: torch.Generator | None = None):
        """Draw joint samples of ``z_{1:T}`` from the smoothing posterior (reparameterised).

        Backward sampling: ``z_T`` from the last smoothed marginal, then each ``z_t`` from
        ``p(z_t | z_{t+1}, y_{<=t})``, so the samples carry the posterior's correlations over
        time (the expectation in eq. 3.17), not only its marginals.

        Args:
            num_samples: draw this many samples per sequence (a leading dimension); None for one.
            generator: optional torch generator for the standard-normal draws.

        Returns:
            ``(N, T, n)``, or ``(num_samples, N, T, n)`` when ``num_samples`` is given.
        """
        shape = (1 if num_samples is None else num_samples, *self.filtered_mean.shape)
        eps = torch.randn(
            shape,
            generator=generator,
            dtype=self.filtered_mean.dtype,
            device=self.filtered_mean.device,
        )
        z = _sample_backward(self, eps)
        return z[0] if num_samples is None else z


def filter_smooth(
    y: Tensor,
    u: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    Q: Tensor,
    R: Tensor,
    mu0: Tensor,
    P0: Tensor,
    *,
    mask: Tensor | None = None,
    jitter: float | None = None,
) -> FilterSmoothResult:
    """Kalman-filter and RTS-smooth a batch of time-varying linear Gaussian sequences.

    Model: ``z_{t+1} = A_t z_t + B_t u_t + w_t``, ``w_t ~ N(0, Q_t)``;
    ``y_t = C_t z_t + v_t``, ``v_t ~ N(0, R_t)``; ``z_0 ~ N(mu0, P0)``.

    Args:
        y: ``(N, T, l)`` measurements. Non-finite rows count as missing.
        u: ``(N, T, m)`` controls; ``u[:, t]`` acts between steps ``t`` and ``t+1``.
        A: ``(N, T, n, n)`` transition matrices (``A[:, T-1]`` is unused).
        B: ``(N, T, n, m)`` control matrices (``B[:, T-1]`` is unused).
        C: ``(N, T, l, n)`` measurement matrices.
        Q: process noise, ``(n, n)`` or anything broadcastable to ``(N, T, n, n)``.
        R: measurement noise, ``(l, l)`` or broadcastable to ``(N, T, l, l)``.
        mu0: ``(N, n)`` prior mean of ``z_0``.
        P0: ``(N, n, n)`` prior covariance of ``z_0`` (or broadcastable, e.g. ``(n, n)``).
        mask: optional ``(N, T)`` bool, False where the measurement is missing: that step keeps
            its prediction (no update). Steps with non-finite ``y`` are missing as well.
        jitter: relative jitter added to the diagonal of every matrix that is factorised
            (times ``1 + mean |diagonal|``); None: :func:`default_jitter` of the dtype of
            ``y``; 0 disables it.

    Returns:
        A :class:`FilterSmoothResult` in the dtype of ``y``.

    Raises:
        ValueError: if shapes disagree (the message names the argument).
    """
    N, T, n, l, m = _check_shapes(y, u, A, B, C, mu0)
    dtype, device = y.dtype, y.device
    jitter = default_jitter(dtype) if jitter is None else jitter
    cast = lambda x: torch.as_tensor(x, dtype=dtype, device=device)  # noqa: E731
    u, A, B, C = cast(u), cast(A), cast(B), cast(C)
    Q = _broadcast(cast(Q), (N, T, n, n), "Q")
    R = _broadcast(cast(R), (N, T, l, l), "R")
    mu0 = cast(mu0)
    P0 = _broadcast(cast(P0), (N, n, n), "P0")
    observed = torch.isfinite(y).all(-1)
    if mask is not None:
        observed = observed & _check_mask(mask, N, T).to(device)
    # Missing steps: zero measurement and identity noise, so no NaN or inf enters the graph;
    # their gain is then zeroed, which leaves the prediction untouched.
    y = torch.where(observed[..., None], y, torch.zeros((), dtype=dtype, device=device))
    eye_l = torch.eye(l, dtype=dtype, device=device)
    R = torch.where(observed[..., None, None], R, eye_l)
    fwd = _filter(y, u, A, B, C, Q, R, mu0, P0, observed.to(dtype), jitter)
    return _smooth(fwd, A, Q, jitter)


def _check_shapes(y, u, A, B, C, mu0) -> tuple[int, int, int, int, int]:
    if y.dim() != 3:
        raise ValueError(f"filter_smooth: y must be (N, T, l), got shape {tuple(y.shape)}")
    N, T, l = y.shape
    if mu0.dim() != 2 or mu0.shape[0] != N:
        raise ValueError(f"filter_smooth: mu0 must be (N={N}, n), got {tuple(mu0.shape)}")
    n = mu0.shape[1]
    m = u.shape[-1] if u.dim() == 3 else -1
    expected = {
        "u": (u, (N, T, m)),
        "A": (A, (N, T, n, n)),
        "B": (B, (N, T, n, m)),
        "C": (C, (N, T, l, n)),
    }
    for name, (tensor, shape) in expected.items():
        if tuple(tensor.shape) != shape:
            raise ValueError(
                f"filter_smooth: {name} must have shape {shape} for y {tuple(y.shape)} and "
                f"mu0 {tuple(mu0.shape)}, got {tuple(tensor.shape)}"
            )
    if T < 1:
        raise ValueError("filter_smooth: y must hold at least one time step")
    return N, T, n, l, m


def _broadcast(x: Tensor, shape: tuple[int, ...], name: str) -> Tensor:
    try:
        return torch.broadcast_to(x, shape)
    except RuntimeError as err:
        raise ValueError(
            f"filter_smooth: {name} of shape {tuple(x.shape)} does not broadcast to {shape}"
        ) from err


def _check_mask(mask: Tensor, N: int, T: int) -> Tensor:
    if tuple(mask.shape) != (N, T):
        raise ValueError(f"filter_smooth: mask must be (N={N}, T={T}), got {tuple(mask.shape)}")
    return mask.bool()


def _sym(P: Tensor) -> Tensor:
    return 0.5 * (P + P.transpose(-1, -2))


def _with_jitter(P: Tensor, jitter: float) -> Tensor:
    """``P + jitter * (1 + mean |diag P|) I``: relative, so it still counts in float32 when
    the covariances are large (the prior is 20 I), absolute near zero."""
    if jitter == 0:
        return P
    eye = torch.eye(P.shape[-1], dtype=P.dtype, device=P.device)
    scale = 1.0 + torch.diagonal(P, dim1=-2, dim2=-1).abs().mean(-1).detach()
    return P + (jitter * scale)[..., None, None] * eye


def _filter(y, u, A, B, C, Q, R, mu0, P0, weight, jitter) -> dict[str, Tensor]:
    """Forward pass: predict, then a Joseph-form update weighted by ``weight`` (0 = missing)."""
    T, n, l = y.shape[1], mu0.shape[-1], y.shape[-1]
    eye_n = torch.eye(n, dtype=y.dtype, device=y.device)
    m_pred, P_pred, m_filt, P_filt = [], [], [], []
    loglik = y.new_zeros(y.shape[0])
    m, P = mu0, _sym(P0)
    for t in range(T):
        if t > 0:
            m = matvec(A[:, t - 1], m) + matvec(B[:, t - 1], u[:, t - 1])
            P = _sym(A[:, t - 1] @ P @ A[:, t - 1].transpose(-1, -2) + Q[:, t - 1])
        m_pred.append(m)
        P_pred.append(P)
        Ct, Rt, w = C[:, t], R[:, t], weight[:, t]
        S = _with_jitter(_sym(Ct @ P @ Ct.transpose(-1, -2) + Rt), jitter)
        L = torch.linalg.cholesky(S)
        innov = y[:, t] - matvec(Ct, m)
        # K^T = S^{-1} C P  (S and P symmetric); zero gain where the measurement is missing.
        K = torch.cholesky_solve(Ct @ P, L).transpose(-1, -2) * w[:, None, None]
        m = m + matvec(K, innov)
        IKC = eye_n - K @ Ct
        P = _sym(IKC @ P @ IKC.transpose(-1, -2) + K @ Rt @ K.transpose(-1, -2))
        m_filt.append(m)
        P_filt.append(P)
        loglik = loglik + w * _gaussian_logpdf(innov, L, l)
    return {
        "m_pred": torch.stack(m_pred, 1),
        "P_pred": torch.stack(P_pred, 1),
        "m_filt": torch.stack(m_filt, 1),
        "P_filt": torch.stack(P_filt, 1),
        "loglik": loglik,
    }


def _gaussian_logpdf(r: Tensor, L: Tensor, dim: int) -> Tensor:
    """``log N(r; 0, L L^T)`` from the Cholesky factor ``L``."""
    white = torch.linalg.solve_triangular(L, r.unsqueeze(-1), upper=False).squeeze(-1)
    logdet = 2.0 * torch.log(torch.diagonal(L, dim1=-2, dim2=-1)).sum(-1)
    return -0.5 * (white.pow(2).sum(-1) + logdet + dim * math.log(2.0 * math.pi))


def _smooth(fwd: dict[str, Tensor], A: Tensor, Q: Tensor, jitter: float) -> FilterSmoothResult:
    """Backward RTS pass in the PSD-preserving form.

    ``P_s,t = (I - J A) P_f (I - J A)^T + J Q J^T + J P_s,t+1 J^T`` equals the textbook
    ``P_f + J (P_s,t+1 - P_p,t+1) J^T`` in exact arithmetic but is a sum of PSD terms.
    """
    m_f, P_f, m_p, P_p = fwd["m_filt"], fwd["P_filt"], fwd["m_pred"], fwd["P_pred"]
    T, n = m_f.shape[1], m_f.shape[-1]
    eye_n = torch.eye(n, dtype=m_f.dtype, device=m_f.device)
    m_s, P_s = [m_f[:, -1]], [P_f[:, -1]]
    gains, back_covs = [], []
    for t in range(T - 2, -1, -1):
        At, Pf = A[:, t], P_f[:, t]
        L = torch.linalg.cholesky(_with_jitter(P_p[:, t + 1], jitter))
        J = torch.cholesky_solve(At @ Pf, L).transpose(-1, -2)  # J = P_f A^T P_p^{-1}
        IJA = eye_n - J @ At
        back = _sym(IJA @ Pf @ IJA.transpose(-1, -2) + J @ Q[:, t] @ J.transpose(-1, -2))
        m_s.append(m_f[:, t] + matvec(J, m_s[-1] - m_p[:, t + 1]))
        P_s.append(_sym(back + J @ P_s[-1] @ J.transpose(-1, -2)))
        gains.append(J)
        back_covs.append(back)
    empty = m_f.new_zeros(m_f.shape[0], 0, n, n)
    stack_rev = lambda xs: torch.stack(xs[::-1], 1) if xs else empty  # noqa: E731
    return FilterSmoothResult(
        filtered_mean=m_f,
        filtered_cov=P_f,
        smoothed_mean=torch.stack(m_s[::-1], 1),
        smoothed_cov=torch.stack(P_s[::-1], 1),
        predicted_mean=m_p,
        predicted_cov=P_p,
        smoother_gain=stack_rev(gains),
        log_likelihood=fwd["loglik"],
        _backward_cov=stack_rev(back_covs),
    )


def _sample_backward(res: FilterSmoothResult, eps: Tensor) -> Tensor:
    """Map standard normals ``eps (S, N, T, n)`` to joint smoothing-posterior samples."""
    T = res.filtered_mean.shape[1]
    jitter = default_jitter(eps.dtype)
    chol = lambda P: torch.linalg.cholesky(_with_jitter(P, jitter))  # noqa: E731
    z = res.smoothed_mean[:, -1] + matvec(chol(res.smoothed_cov[:, -1]), eps[:, :, -1])
    samples = [z]
    for t in range(T - 2, -1, -1):
        J = res.smoother_gain[:, t]
        mean = res.filtered_mean[:, t] + matvec(J, z - res.predicted_mean[:, t + 1])
        z = mean + matvec(chol(res._backward_cov[:, t]), eps[:, :, t])
        samples.append(z)
    return torch.stack(samples[::-1], 2)
