"""filter_smooth against an independent dense-Gaussian computation, in float64.

The reference never runs a recursion: it builds the joint Gaussian of ``z_{0:T-1}`` and of the
measurements directly and conditions it with one linear solve, so an error in the Kalman or RTS
recursions (gains, time indexing, Joseph form, masking) cannot cancel out.
"""

import numpy as np
import pytest
import torch

from robossl_ssm.lgssm import default_jitter, filter_smooth


def _random_system(N=3, T=6, n=3, l=2, m=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    r = lambda *s: torch.randn(*s, generator=g, dtype=torch.float64)  # noqa: E731
    A = torch.eye(n, dtype=torch.float64) + 0.3 * r(N, T, n, n)
    B = r(N, T, n, m)
    C = r(N, T, l, n)
    Lq = 0.3 * r(n, n)
    Q = Lq @ Lq.T + 0.05 * torch.eye(n, dtype=torch.float64)
    Lr = 0.5 * r(N, T, l, l)
    R = Lr @ Lr.transpose(-1, -2) + 0.1 * torch.eye(l, dtype=torch.float64)
    mu0 = r(N, n)
    L0 = r(N, n, n)
    P0 = L0 @ L0.transpose(-1, -2) + 2.0 * torch.eye(n, dtype=torch.float64)
    y = r(N, T, l)
    u = r(N, T, m)
    return dict(y=y, u=u, A=A, B=B, C=C, Q=Q, R=R, mu0=mu0, P0=P0)


def _dense_prior(A, B, Q, u, mu0, P0):
    """Mean and covariance of the stacked ``z_{0:T-1}`` under the dynamics alone."""
    T, n = A.shape[0], mu0.shape[0]
    G = np.zeros((T * n, T * n))  # z = mean + G e, e = (z0 - mu0, w_0, ..., w_{T-2})
    D = np.zeros((T * n, T * n))
    D[:n, :n] = P0
    for s in range(1, T):
        D[s * n : (s + 1) * n, s * n : (s + 1) * n] = Q
    mean = [mu0]
    for t in range(1, T):
        mean.append(A[t - 1] @ mean[-1] + B[t - 1] @ u[t - 1])
    for s in range(T):
        block = np.eye(n)
        for t in range(s, T):
            G[t * n : (t + 1) * n, s * n : (s + 1) * n] = block
            block = A[t] @ block
    return np.concatenate(mean), G @ D @ G.T


def _dense_condition(mean, cov, y, C, R, steps, n):
    """Condition the stacked prior on the measurements of ``steps``; also the evidence."""
    T, l = y.shape
    if not steps:
        return mean, cov, 0.0
    H = np.zeros((len(steps) * l, T * n))
    Rb = np.zeros((len(steps) * l, len(steps) * l))
    for i, t in enumerate(steps):
        H[i * l : (i + 1) * l, t * n : (t + 1) * n] = C[t]
        Rb[i * l : (i + 1) * l, i * l : (i + 1) * l] = R[t]
    yv = np.concatenate([y[t] for t in steps])
    S = H @ cov @ H.T + Rb
    K = np.linalg.solve(S, H @ cov).T
    r = yv - H @ mean
    _, logdet = np.linalg.slogdet(S)
    loglik = -0.5 * (r @ np.linalg.solve(S, r) + logdet + len(yv) * np.log(2 * np.pi))
    return mean + K @ r, cov - K @ H @ cov, loglik


def _reference(sys, observed):
    """Filtered/smoothed moments and evidence of each sequence by dense conditioning."""
    out = {"fm": [], "fc": [], "sm": [], "sc": [], "ll": [], "joint": []}
    np_sys = {k: v.numpy() for k, v in sys.items()}
    Q = np.broadcast_to(np_sys["Q"], (np_sys["A"].shape[1],) + np_sys["Q"].shape[-2:])
    for i in range(np_sys["y"].shape[0]):
        A, B, C = np_sys["A"][i], np_sys["B"][i], np_sys["C"][i]
        y, u, R = np_sys["y"][i], np_sys["u"][i], np_sys["R"][i]
        n, T = A.shape[-1], A.shape[0]
        mean, cov = _dense_prior(A, B, Q[0], u, np_sys["mu0"][i], np_sys["P0"][i])
        obs = [t for t in range(T) if observed[i, t]]
        sm, sc, ll = _dense_condition(mean, cov, y, C, R, obs, n)
        fm, fc = [], []
        for t in range(T):
            m_t, c_t, _ = _dense_condition(mean, cov, y, C, R, [s for s in obs if s <= t], n)
            fm.append(m_t[t * n : (t + 1) * n])
            fc.append(c_t[t * n : (t + 1) * n, t * n : (t + 1) * n])
        out["fm"].append(fm)
        out["fc"].append(fc)
        out["sm"].append(sm.reshape(T, n))
        out["sc"].append([sc[t * n : (t + 1) * n, t * n : (t + 1) * n] for t in range(T)])
        out["ll"].append(ll)
        out["joint"].append(sc)
    return {k: np.asarray(v) for k, v in out.items()}


def _assert_matches(res, ref, atol=1e-8):
    np.testing.assert_allclose(res.filtered_mean.numpy(), ref["fm"], atol=atol)
    np.testing.assert_allclose(res.filtered_cov.numpy(), ref["fc"], atol=atol)
    np.testing.assert_allclose(res.smoothed_mean.numpy(), ref["sm"], atol=atol)
    np.testing.assert_allclose(res.smoothed_cov.numpy(), ref["sc"], atol=atol)
    np.testing.assert_allclose(res.log_likelihood.numpy(), ref["ll"], atol=1e-7)


def test_matches_dense_reference_on_time_varying_system():
    sys = _random_system()
    res = filter_smooth(**sys, jitter=0.0)
    _assert_matches(res, _reference(sys, np.ones((3, 6), bool)))
    assert res.filtered_mean.shape == (3, 6, 3) and res.smoothed_cov.shape == (3, 6, 3, 3)


def test_missing_measurements_by_mask_and_nan_are_skipped():
    sys = _random_system(seed=1)
    mask = torch.ones(3, 6, dtype=torch.bool)
    mask[0, 2] = mask[1, 0] = mask[2, 5] = False
    nan_steps = [(0, 4), (1, 1)]  # NaN frames are missing without being masked
    sys["y"] = sys["y"].clone()
    for i, t in nan_steps:
        sys["y"][i, t] = float("nan")
    sys["y"][0, 2] = float("inf")  # garbage at a masked step never reaches the arithmetic
    res = filter_smooth(**sys, mask=mask, jitter=0.0)
    observed = mask.numpy().copy()
    for i, t in nan_steps:
        observed[i, t] = False
    _assert_matches(res, _reference(sys, observed))
    # A missing step keeps its prediction exactly.
    torch.testing.assert_close(res.filtered_mean[0, 2], res.predicted_mean[0, 2])


def test_gradients_flow_through_smoother_and_stay_finite_with_missing_frames():
    sys = _random_system(N=2, T=4, n=2, l=2, m=1, seed=2)
    sys["y"][0, 1] = float("nan")
    leaves = {k: sys[k].clone().requires_grad_(True) for k in ("y", "A", "B", "C", "R")}
    res = filter_smooth(**{**sys, **leaves})
    loss = res.smoothed_mean.square().sum() + res.smoothed_cov.diagonal(0, -2, -1).sum()
    loss = loss - res.log_likelihood.sum()
    loss.backward()
    for name, leaf in leaves.items():
        assert torch.isfinite(leaf.grad).all(), name
        assert leaf.grad.abs().sum() > 0, name
    assert leaves["y"].grad[0, 1].abs().sum() == 0  # the missing frame has no influence


def test_gradcheck_against_finite_differences():
    sys = _random_system(N=1, T=3, n=2, l=2, m=1, seed=3)

    def smoothed(y, A, C):
        res = filter_smooth(**{**sys, "y": y, "A": A, "C": C}, jitter=0.0)
        return res.smoothed_mean, res.smoothed_cov, res.log_likelihood

    inputs = tuple(sys[k].clone().requires_grad_(True) for k in ("y", "A", "C"))
    assert torch.autograd.gradcheck(smoothed, inputs)


def test_joint_samples_match_smoothing_posterior():
    sys = _random_system(N=1, T=4, n=2, l=2, m=1, seed=4)
    res = filter_smooth(**sys, jitter=0.0)
    ref = _reference(sys, np.ones((1, 4), bool))
    z = res.sample(40000, generator=torch.Generator().manual_seed(0))  # (S, 1, T, n)
    flat = z[:, 0].reshape(z.shape[0], -1).numpy()
    np.testing.assert_allclose(flat.mean(0), ref["sm"][0].ravel(), atol=0.05)
    # The full joint covariance, cross-time blocks included.
    np.testing.assert_allclose(np.cov(flat.T), ref["joint"][0], atol=0.08 * ref["joint"].max())


def test_float32_long_sequences_keep_covariances_positive_definite():
    torch.manual_seed(0)
    N, T, n, l = 8, 64, 3, 2
    A = torch.linalg.matrix_exp(0.2 * torch.randn(N, T, n, n))  # near-rotations, no decay
    C = torch.randn(N, T, l, n)
    res = filter_smooth(
        torch.randn(N, T, l),
        torch.zeros(N, T, 1),
        A,
        torch.zeros(N, T, n, 1),
        C,
        0.08 * torch.eye(n),
        1e-3 * torch.eye(l),
        torch.zeros(N, n),
        20.0 * torch.eye(n),
    )
    for cov in (res.filtered_cov, res.smoothed_cov):
        assert torch.equal(cov, cov.transpose(-1, -2))
        assert torch.linalg.eigvalsh(cov.double()).min() > 0


@pytest.mark.parametrize(
    "name, change, match",
    [
        ("A", lambda s: s["A"][:, :-1], "A must have shape"),
        ("C", lambda s: s["C"][..., :1], "C must have shape"),
        ("R", lambda s: torch.eye(5, dtype=torch.float64), "R of shape"),
        ("mask", lambda s: torch.ones(3, 2, dtype=torch.bool), "mask must be"),
    ],
)
def test_bad_shapes_name_the_argument(name, change, match):
    sys = _random_system()
    kwargs = {**sys}
    if name == "mask":
        kwargs["mask"] = change(sys)
    else:
        kwargs[name] = change(sys)
    with pytest.raises(ValueError, match=match):
        filter_smooth(**kwargs)


def test_single_step_and_broadcast_noise_shapes():
    sys = _random_system(N=2, T=1, seed=5)
    res = filter_smooth(**sys, jitter=0.0)
    _assert_matches(res, _reference(sys, np.ones((2, 1), bool)))
    assert res.smoother_gain.shape == (2, 0, 3, 3) and res.sample().shape == (2, 1, 3)
    # Q given per sequence and step, R as one (l, l) matrix: the same as broadcasting by hand.
    sys = _random_system(seed=6)
    R = sys["R"][0, 0]
    full = filter_smooth(**{**sys, "R": R.expand(3, 6, 2, 2), "Q": sys["Q"].expand(3, 6, 3, 3)})
    short = filter_smooth(**{**sys, "R": R})
    torch.testing.assert_close(full.smoothed_cov, short.smoothed_cov)


def _textbook_kalman_rts(sys):
    """Kalman filter and RTS smoother in plain numpy float64, the textbook equations.

    An independent reference for the default jitter: explicit inverses, the standard
    covariance update ``(I - K C) P`` and ``P_f + J (P_s' - P_p') J^T``, no jitter at all.
    """
    np_sys = {k: v.numpy() for k, v in sys.items()}
    N, T, _ = np_sys["y"].shape
    n = np_sys["mu0"].shape[1]
    Q = np.broadcast_to(np_sys["Q"], (N, T, n, n))
    fm, fc, sm, sc = (np.zeros((N, T, n)), np.zeros((N, T, n, n)), None, None)
    pm, pc = np.zeros((N, T, n)), np.zeros((N, T, n, n))
    for i in range(N):
        A, B, C, R = (np_sys[k][i] for k in ("A", "B", "C", "R"))
        y, u = np_sys["y"][i], np_sys["u"][i]
        m, P = np_sys["mu0"][i], np_sys["P0"][i]
        for t in range(T):
            if t > 0:
                m = A[t - 1] @ m + B[t - 1] @ u[t - 1]
                P = A[t - 1] @ P @ A[t - 1].T + Q[i, t - 1]
            pm[i, t], pc[i, t] = m, P
            K = P @ C[t].T @ np.linalg.inv(C[t] @ P @ C[t].T + R[t])
            m = m + K @ (y[t] - C[t] @ m)
            P = (np.eye(n) - K @ C[t]) @ P
            fm[i, t], fc[i, t] = m, P
    sm, sc = fm.copy(), fc.copy()
    for i in range(N):
        A = np_sys["A"][i]
        for t in range(T - 2, -1, -1):
            J = fc[i, t] @ A[t].T @ np.linalg.inv(pc[i, t + 1])
            sm[i, t] = fm[i, t] + J @ (sm[i, t + 1] - pm[i, t + 1])
            sc[i, t] = fc[i, t] + J @ (sc[i, t + 1] - pc[i, t + 1]) @ J.T
    return {"fm": fm, "fc": fc, "sm": sm, "sc": sc}


def _relative_error(actual, expected):
    return float(np.abs(actual - expected).max() / np.abs(expected).max())


def test_default_jitter_in_float64_agrees_with_a_textbook_filter_to_1e_9():
    # The default jitter scales with the dtype: in float64 it must not bias the moments (a
    # fixed 1e-6 relative jitter did, by 3.6e-5), yet it is the float32 default of ~1e-6.
    sys = _random_system(N=4, T=12, seed=7)
    sys["P0"] = 20.0 * torch.eye(3, dtype=torch.float64).expand(4, 3, 3)  # the model's prior
    ref = _textbook_kalman_rts(sys)
    res = filter_smooth(**sys)
    moments = {
        "fm": res.filtered_mean,
        "fc": res.filtered_cov,
        "sm": res.smoothed_mean,
        "sc": res.smoothed_cov,
    }
    for name, value in moments.items():
        assert _relative_error(value.numpy(), ref[name]) < 1e-9, name
    biased = filter_smooth(**sys, jitter=1e-6)
    assert _relative_error(biased.smoothed_cov.numpy(), ref["sc"]) > 1e-7  # the test can fail
    assert default_jitter(torch.float32) == pytest.approx(1e-6, rel=0.1)
