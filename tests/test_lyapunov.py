"""The accurate discrete Lyapunov solver (issue 22): against extended-precision references on a
small case (mpmath, 50 digits) and on the high-gain LQG loops of the limit (numpy longdouble
doubling refined with its own extended-precision residual), and the predictor's Schur route
against its modal route."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from hddbench.core.lyapunov import solve_stein, stein_residual

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _mp_stein(A, Q, dps=50):
    """P = A P A^T + Q by the Kronecker system (I - A (x) A) vec P = vec Q in mpmath."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = dps
    n = A.shape[0]
    Am = mpmath.matrix(A.tolist())
    K = mpmath.eye(n * n)
    for i in range(n):
        for j in range(n):
            for k in range(n):
                for m in range(n):
                    K[i * n + j, k * n + m] -= Am[i, k] * Am[j, m]
    q = mpmath.matrix([Q[i, j] for i in range(n) for j in range(n)])
    x = mpmath.lu_solve(K, q)
    return np.array([[float(x[i * n + j]) for j in range(n)] for i in range(n)])


def _nonnormal(n, radius, seed):
    """A real, strongly non-normal A with poles near z = 1 and z = -1 (like a high-gain loop)."""
    rng = np.random.default_rng(seed)
    lam = radius * np.concatenate([np.ones(n // 2), -np.ones(n - n // 2)])
    lam *= 1 - 1e-3 * rng.uniform(size=n)
    V = np.eye(n) + 30 * np.triu(rng.standard_normal((n, n)), 1)
    return V @ np.diag(lam) @ np.linalg.inv(V)


def test_small_case_against_mpmath():
    A = _nonnormal(6, 0.9995, 1)
    B = np.random.default_rng(2).standard_normal((6, 2))
    Q = B @ B.T
    ref = _mp_stein(A, Q)
    P = solve_stein(A, Q)
    err = np.max(np.abs(P - ref)) / np.max(np.abs(ref))
    assert err < 1e-10
    assert stein_residual(A, Q, P) < 1e-15


def _reference(A, Q):
    """Extended-precision reference, independent of solve_stein: doubling in longdouble,
    refined with scipy's solver on the longdouble residual until the correction stalls."""
    Al = A.astype(np.longdouble)
    P = Q.astype(np.longdouble)
    Ak = Al.copy()
    for _ in range(60):
        P = P + Ak @ P @ Ak.T
        Ak = Ak @ Ak
        if np.max(np.abs(Ak)) < 1e-40:
            break
    for _ in range(4):
        R = Al @ P @ Al.T + Q - P
        P = P + solve_discrete_lyapunov(A, np.asarray(R, float)).astype(np.longdouble)
    R = Al @ P @ Al.T + Q - P
    assert float(np.max(np.abs(R)) / np.max(np.abs(P))) < 1e-17
    return P


@pytest.fixture(scope="module")
def lqg_loops():
    from hddbench.config import load_experiment
    from hddbench.core.controller import HoldSchedule
    from hddbench.core.loop import close_loop
    from hddbench.problems.nss_tf.limit import case_limit, limit_controller
    from hddbench.problems.nss_tf.predict import _augmented, noise_model

    cfg = load_experiment(CONFIGS / "experiments" / "nss-v1-demo.yaml")
    timing = cfg.plants.timing
    noise = noise_model(cfg.disturbances.to_spec(), timing)
    out = []
    for case, r in ((0, 1), (0, 2), (17, 4)):
        hold = HoldSchedule.uniform(r)
        lim = case_limit(cfg.plants[case], hold, timing, noise, 8, intersample=False)
        ctrl = limit_controller(lim.solutions["samples"], hold, timing.sample_time)
        loop = close_loop(cfg.plants[case], ctrl, timing, 8)
        A, B, C, _ = _augmented(loop, noise, np.array([0]))
        out.append((A, B[:, :-1] @ B[:, :-1].T, C))
    return out


def test_high_gain_lqg_loops_to_1e_10(lqg_loops):
    for A, Q, C in lqg_loops:
        assert np.max(np.abs(np.linalg.eigvals(A))) > 0.998  # high gain: poles near |z| = 1
        ref = _reference(A, Q)
        vref = float((C.astype(np.longdouble) @ ref @ C.T.astype(np.longdouble))[0, 0])
        P = solve_stein(A, Q)
        assert float(np.max(np.abs(P - ref)) / np.max(np.abs(ref))) < 1e-10
        assert abs((C @ P @ C.T)[0, 0] - vref) / vref < 1e-10


def test_predictor_schur_route_matches_modal_route(monkeypatch):
    """The demo's loops (well conditioned) through both routes of the predictor."""
    import hddbench.problems.nss_tf.predict as predict
    from hddbench.config import load_experiment

    cfg = load_experiment(CONFIGS / "experiments" / "nss-v1-demo.yaml").with_cases("0,13")
    modal = predict.predict_experiment(cfg)
    monkeypatch.setattr(predict, "_MODAL_COND", 0.0)
    schur = predict.predict_experiment(cfg)
    for a, b in zip(modal.cases, schur.cases, strict=True):
        assert a["modal"] and not b["modal"]
        for key in ("nrpe_3sigma", "pes_3sigma", "position_3sigma", "pes_random_3sigma"):
            assert b[key] == pytest.approx(a[key], rel=1e-10)


def test_unstable_matrix_is_refused():
    with pytest.raises(ValueError, match="unit circle"):
        solve_stein(np.diag([0.5, 1.0]), np.eye(2))
