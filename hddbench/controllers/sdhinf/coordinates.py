"""Realisation-free coordinates for the hold function: the closed loop's principal directions.

``H(t)`` of eq. (2) multiplies the controller state ``xhat[k] = [x_c[k]; y[k]]``
(SDHINF.md section 4), so its curves, the paper's ``J`` (eq. (6)) and
``sigma_max(M - Btilde Hc)`` (eqs. (7)-(10)) all change with the controller's state basis,
which a synthesis or a minimal realisation picks arbitrarily. A change of basis
``xhat = T xhat'`` maps ``H -> H T`` and the closed-loop covariance ``Sigma`` of ``xhat`` to
``T^-1 Sigma T^-T``, so ``H Sigma^(1/2)`` is unique up to an orthogonal factor. The
*principal hold* ``Hp = H Sigma^(1/2) V`` (``V`` from the SVD of ``H Sigma^(1/2)``, columns
ordered by energy, signs fixed) removes that factor too:

* column ``j`` of ``Hp`` is the waveform, within one period, of the ``j``-th principal
  component of the control signal ``u(t) = H(t) xhat[k]`` in closed loop;
* ``||Hp(t) - Hp(s)||`` is the RMS difference of ``u(t)`` and ``u(s)``, and ``J`` and
  ``sigma_max`` computed with ``Hp`` are properties of the loop, not of the realisation.

``Sigma`` is the stationary covariance of ``xhat`` when the lifted design problem's
exogenous inputs (fast-sampled ``w`` and the discrete noise ``v``) are unit white noise:
``P = Acl P Acl^T + Bcl Bcl^T`` on the Schur-stable closed loop of
:func:`~.synthesis.closed_loop`, ``xhat = [x_c; C2 xi + D21 w]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_discrete_lyapunov

from .problem import HinfProblem
from .synthesis import LiftedController, closed_loop

__all__ = ["state_covariance", "principal_hold", "hold_flatness"]


def state_covariance(problem: HinfProblem, K: LiftedController) -> NDArray[np.float64]:
    """Closed-loop covariance of ``xhat = [x_c; y]`` (``n_c + n_y`` square), unit white inputs.

    Raises
    ------
    ValueError
        When the closed loop is not Schur stable (no stationary covariance).
    """
    Acl, Bcl, _, _ = closed_loop(problem, K)
    if np.max(np.abs(np.linalg.eigvals(Acl))) >= 1.0:
        raise ValueError("the closed loop is not Schur stable: no stationary covariance")
    P = solve_discrete_lyapunov(Acl, Bcl @ Bcl.T)
    n, nk, ny = problem.n, K.order, problem.nmeas
    T = np.zeros((nk + ny, n + nk))
    T[:nk, n:] = np.eye(nk)
    T[nk:, :n] = problem.C2
    S = T @ P @ T.T
    # y[k] = C2 xi[k] + D21 w[k]: w[k] is independent of xi[k].
    S[nk:, nk:] += problem.D21 @ problem.D21.T
    return 0.5 * (S + S.T)


def principal_hold(
    H: NDArray[np.float64], covariance: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``Hp = H Sigma^(1/2) V`` (module docstring): Nf x rank, columns by decreasing energy.

    Each column's largest-magnitude entry is positive; directions of ``xhat`` that reach no
    output (zero singular value) are dropped.
    """
    lam, U = np.linalg.eigh(0.5 * (covariance + covariance.T))
    root = (U * np.sqrt(np.clip(lam, 0.0, None))) @ U.T
    G = np.asarray(H, float) @ root
    Uh, s, _ = np.linalg.svd(G, full_matrices=False)
    keep = s > 1e-12 * max(float(s[0]), 1e-300) if s.size else np.zeros(0, bool)
    Hp = Uh[:, keep] * s[keep]
    idx = np.argmax(np.abs(Hp), axis=0)
    signs = np.sign(Hp[idx, np.arange(Hp.shape[1])])
    signs[signs == 0] = 1.0
    return Hp * signs


def hold_flatness(Hp: NDArray[np.float64], until: float = 0.7) -> float:
    """``max_{t < until} ||Hp(t) - Hp(0)|| / max_t ||Hp(t)||`` over the cells [-].

    With the principal hold this is the largest RMS change of the control within
    ``[0, until Ts)`` relative to its largest RMS value: 0 for a hold that does not move
    before ``until Ts`` (the paper's Fig. 6 claim, ``until = 0.7``). Cells are uniform;
    a cell counts when it starts before ``until``.
    """
    H = np.asarray(Hp, float)
    nf = H.shape[0]
    starts = np.arange(nf) / nf
    dev = np.linalg.norm(H - H[0], axis=1)
    top = float(np.max(np.linalg.norm(H, axis=1)))
    return float(np.max(dev[starts < until]) / top) if top > 0 else 0.0
