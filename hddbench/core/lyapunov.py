"""Accurate discrete Lyapunov (Stein) equations ``P = A P A^T + Q`` for loops near instability.

``scipy.linalg.solve_discrete_lyapunov`` maps the equation to a continuous one through the
bilinear transform ``(A - I)(A + I)^-1`` above 10 states; on high-gain loops (poles near
``z = 1`` and ``z = -1`` at once, eigenvectors far from orthogonal) that costs up to 1e-7
relative accuracy.  Here the equation is solved in the complex Schur basis of ``A`` itself
(Kitagawa's column recursion, the discrete Bartels-Stewart method):

    A = U T U^H,   Y = U^H P U,   Y - T Y T^H = U^H Q U = Qt

column ``j`` (from the last) solves the upper triangular system
``(I - conj(T_jj) T) y_j = qt_j + T sum_{l > j} conj(T_jl) y_l``.  The result is refined
twice by solving the same equation for the residual ``A P A^T + Q - P`` computed in extended
precision (``numpy.longdouble``, 64-bit mantissa on x86; mixed-precision iterative refinement,
Higham, *Accuracy and Stability of Numerical Algorithms*, 2002, sec. 12.1): each step
multiplies the error by about ``cond * eps``, so loops whose equation has a condition number
up to ~1e6 get the solution to ~1e-13 instead of ``cond * eps``.  Where ``longdouble`` is
plain double (MSVC, Apple arm64) the refinement still removes the recursion's own rounding.
:func:`stein_residual` is the relative residual a caller can check.

The adjoint equation of a cost ``tr(C P C^T)`` is the same equation with ``A^T`` (used for
analytic gradients; :mod:`hddbench.core.h2`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import schur
from scipy.linalg.lapack import ztrtrs

__all__ = ["solve_stein", "stein_residual"]

#: Refinement steps on the residual (one suffices in practice; the second is nearly free).
_REFINE = 2


def _schur_solve(
    T: NDArray[np.complex128], U: NDArray[np.complex128], Q: NDArray[np.float64]
) -> NDArray[np.float64]:
    """One solve of ``P = A P A^T + Q`` with ``A = U T U^H`` (module docstring)."""
    n = T.shape[0]
    Qt = U.conj().T @ Q @ U
    Y = np.zeros((n, n), complex)
    eye = np.eye(n)
    for j in range(n - 1, -1, -1):
        rhs = Qt[:, j].copy()
        if j < n - 1:
            rhs += T @ (Y[:, j + 1 :] @ T[j, j + 1 :].conj())
        M = eye - T[j, j].conj() * T
        Y[:, j], info = ztrtrs(M, rhs)  # LAPACK's triangular solve (no wrapper overhead)
        if info != 0:
            raise ValueError("singular Stein equation: two poles z_i, z_j with z_i conj(z_j) = 1")
    P = (U @ Y @ U.conj().T).real
    return 0.5 * (P + P.T)


def solve_stein(
    A: NDArray[np.float64], Q: NDArray[np.float64], refine: int = _REFINE
) -> NDArray[np.float64]:
    """Solution of ``P = A P A^T + Q`` (A Schur stable, Q symmetric), accurate to its conditioning.

    Parameters
    ----------
    A : ndarray (n, n)
        Spectral radius below 1.
    Q : ndarray (n, n)
        Symmetric.
    refine : int
        Extended-precision refinement steps (0: the Schur recursion alone, backward stable,
        for optimisers that need speed more than the last digits).

    Returns
    -------
    ndarray (n, n)
        The symmetric solution ``P = sum_k A^k Q A^T^k``.

    Raises
    ------
    ValueError
        When ``A`` has an eigenvalue on or outside the unit circle (no stationary solution).
    """
    A = np.asarray(A, float)
    Q = np.asarray(Q, float)
    n = A.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    T, U = schur(A.astype(complex), output="complex")
    if np.max(np.abs(np.diag(T))) >= 1.0:
        raise ValueError(
            "the discrete Lyapunov equation has no stationary solution: the loop has a pole on "
            f"or outside the unit circle (|z| = {np.max(np.abs(np.diag(T))):.6g})"
        )
    Qs = 0.5 * (Q + Q.T)
    P = _schur_solve(T, U, Qs)
    Al, Ql = A.astype(np.longdouble), Qs.astype(np.longdouble)
    Pl = P.astype(np.longdouble)
    for _ in range(refine):
        R = Al @ Pl @ Al.T + Ql - Pl  # the residual in extended precision
        Rd = np.asarray(R, float)
        Pl = Pl + _schur_solve(T, U, 0.5 * (Rd + Rd.T)).astype(np.longdouble)
    P = np.asarray(Pl, float)
    return 0.5 * (P + P.T)


def stein_residual(
    A: NDArray[np.float64], Q: NDArray[np.float64], P: NDArray[np.float64]
) -> float:
    """Relative residual ``|A P A^T + Q - P| / (|A| |P| |A| + |Q|)`` (Frobenius norms)."""
    R = A @ P @ A.T + Q - P
    scale = np.linalg.norm(A) ** 2 * np.linalg.norm(P) + np.linalg.norm(Q)
    return float(np.linalg.norm(R) / scale) if scale > 0 else 0.0
