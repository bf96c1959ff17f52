"""Minimum-variance (H2 / LQG) output feedback of a discrete plant: the best any controller can do.

The plant, driven by unit white noise ``w`` (all disturbance models already in its state)::

    x[k+1] = A x[k] + B w[k] + Bu u[k]
    z[k]   = Cz x[k] + Dz w[k] + Dzu u[k]          (the error whose variance is the figure)
    y[k]   = Cy x[k] + Dy w[k]                      (the measurement; Dy Dy^T > 0)

``u[k]`` may depend on ``y[0..k]`` (a controller with feedthrough).  Over every linear causal
controller (and, the noise being Gaussian, every causal one) the stationary cost
``J = E|z|^2 + rho E|u|^2`` is minimised by the separation principle (Anderson & Moore,
*Optimal Control: Linear Quadratic Methods*, 1990, sec. 8.2; *Optimal Filtering*, 1979,
sec. 5.5 for the filtered estimate with correlated noise):

1. **Full information** (``x[k]`` and ``w[k]`` known).  With ``Rc = Dzu^T Dzu + rho I`` the
   control Riccati equation ``X = A^T X A + Cz^T Cz - (A^T X Bu + Cz^T Dzu) V^-1 (.)^T``,
   ``V = Bu^T X Bu + Rc`` (``scipy.linalg.solve_discrete_are`` with the cross term) gives
   ``u = -Kx x - Kw w``, ``Kx = V^-1 (Bu^T X A + Dzu^T Cz)``, ``Kw = V^-1 (Bu^T X B + Dzu^T Dz)``
   and the cost ``J_FI = tr(B^T X B + Dz^T Dz - Kw^T V Kw)`` (completing the square in ``u``).
2. **Estimation.**  The filter Riccati equation ``P = A P A^T + B B^T - (A P Cy^T + B Dy^T)
   Psi^-1 (.)^T``, ``Psi = Cy P Cy^T + Dy Dy^T``, gives the one-step prediction ``xh[k|k-1]``
   with error covariance ``P`` and the innovation ``nu = y - Cy xh`` (white, covariance Psi).
   The current measurement updates both ``x`` and ``w``: ``xh[k|k] = xh + P Cy^T Psi^-1 nu``,
   ``wh[k|k] = Dy^T Psi^-1 nu``; the error of ``[x; w]`` has covariance
   ``Sigma = diag(P, I) - M Psi^-1 M^T``, ``M = [P Cy^T; Dy^T]``.
3. **Certainty equivalence**: ``u = -Kx xh[k|k] - Kw wh[k|k]`` and, because any causal ``u``
   costs ``J_FI + E|V^{1/2} (u - u_FI)|^2``, the minimum is
   ``J = J_FI + tr([Kx Kw]^T V [Kx Kw] Sigma)``.

:func:`solve_h2` returns that controller as a state space in ``y`` and the cost split into
``E|z|^2`` and ``E|u|^2`` from one Lyapunov equation of the estimate (``xh`` is driven by the
innovations only; :func:`hddbench.core.lyapunov.solve_stein`).  :func:`h2_limit` takes
``rho -> 0`` (relative to the plant's own scale) and records the convergence.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_discrete_are

from .lyapunov import solve_stein

__all__ = [
    "H2Plant",
    "H2Filter",
    "H2Solution",
    "H2Limit",
    "h2_filter",
    "solve_h2",
    "h2_limit",
    "rho_scale",
    "RHO_STEPS",
]

#: Relative control penalties of the limit, largest first (``rho = step * rho_scale``).
RHO_STEPS = (1e-2, 1e-4, 1e-6, 1e-8, 1e-10)


@dataclass(frozen=True)
class H2Plant:
    """A discrete plant in the form of the module docstring (``w`` unit white).

    Attributes
    ----------
    A, B, Bu : ndarray
        (n, n), (n, nw), (n, nu).
    Cz, Dz, Dzu : ndarray
        (nz, n), (nz, nw), (nz, nu): the penalised error.
    Cy, Dy : ndarray
        (ny, n), (ny, nw): the measurement (``Dy Dy^T`` must be positive definite).
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    Bu: NDArray[np.float64]
    Cz: NDArray[np.float64]
    Dz: NDArray[np.float64]
    Dzu: NDArray[np.float64]
    Cy: NDArray[np.float64]
    Dy: NDArray[np.float64]

    @property
    def order(self) -> int:
        """Number of states n."""
        return int(self.A.shape[0])


@dataclass(frozen=True)
class H2Filter:
    """The estimation half (module docstring, step 2); independent of the cost and of rho.

    Attributes
    ----------
    P : ndarray (n, n)
        Error covariance of the one-step prediction ``xh[k|k-1]``.
    Psi : ndarray (ny, ny)
        Innovation covariance.
    Lx, Lw : ndarray
        ``P Cy^T Psi^-1`` and ``Dy^T Psi^-1``: the current measurement's update of x and w.
    """

    P: NDArray[np.float64]
    Psi: NDArray[np.float64]
    Lx: NDArray[np.float64]
    Lw: NDArray[np.float64]


@dataclass(frozen=True)
class H2Solution:
    """The optimal controller of one penalty and what it achieves.

    Attributes
    ----------
    plant : H2Plant
    rho : float
        Control penalty [z unit^2 / u unit^2].
    error_variance : float
        ``E|z|^2`` of the closed loop (stationary).
    control_variance : float
        ``E|u|^2``.
    cost : float
        ``J`` from the Riccati solutions (module docstring, step 3); equals
        ``error_variance + rho control_variance`` to rounding.
    Ac, Bc, Cc, Dc : ndarray
        The controller ``xc+ = Ac xc + Bc y``, ``u = Cc xc + Dc y`` (input the measurement y).
    Kx, Gn : ndarray
        ``u = -Kx xh[k|k-1] - Gn nu``.
    Pi : ndarray (n, n)
        Stationary covariance of the estimate ``xh[k|k-1]``.
    filter : H2Filter
    """

    plant: H2Plant
    rho: float
    error_variance: float
    control_variance: float
    cost: float
    Ac: NDArray[np.float64]
    Bc: NDArray[np.float64]
    Cc: NDArray[np.float64]
    Dc: NDArray[np.float64]
    Kx: NDArray[np.float64]
    Gn: NDArray[np.float64]
    Pi: NDArray[np.float64]
    filter: H2Filter

    def output_variance(
        self, C: NDArray[np.float64], D: NDArray[np.float64], Du: NDArray[np.float64]
    ) -> float:
        """``E|C x + D w + Du u|^2`` of this closed loop (any output, not only the cost's).

        ``x = xh + e`` with the estimate ``xh`` (covariance Pi) orthogonal to the prediction
        error ``e`` (covariance P) and to ``w[k]``; ``u = -Kx xh - Gn (Cy e + Dy w)``.
        """
        p, f = self.plant, self.filter
        Cx = C - Du @ self.Kx
        Ce = C - Du @ self.Gn @ p.Cy
        De = D - Du @ self.Gn @ p.Dy
        return float(np.trace(Cx @ self.Pi @ Cx.T) + np.trace(Ce @ f.P @ Ce.T) + np.sum(De * De))


@dataclass(frozen=True)
class H2Limit:
    """The minimum of ``E|z|^2`` as ``rho -> 0``, with the sequence that shows the convergence.

    Attributes
    ----------
    error_variance : float
        ``E|z|^2`` at the smallest penalty (the limit).
    solutions : tuple of H2Solution
        One per penalty, largest first.
    rho_scale : float
        The penalties are ``RHO_STEPS * rho_scale``.
    """

    error_variance: float
    solutions: tuple[H2Solution, ...]
    rho_scale: float

    @property
    def best(self) -> H2Solution:
        """The solution at the smallest penalty (its controller reaches the limit)."""
        return self.solutions[-1]

    @property
    def converged(self) -> float:
        """Relative change of ``E|z|^2`` between the last two penalties."""
        if len(self.solutions) < 2:
            return float("nan")
        a, b = self.solutions[-2].error_variance, self.solutions[-1].error_variance
        return abs(a - b) / b


def rho_scale(plant: H2Plant) -> float:
    """A natural penalty scale: ``|z|^2`` one step after a unit control, per control input.

    ``|Cz Bu + Dzu|^2`` wherever ``u`` reaches ``z`` at once, plus ``|Cz A Bu|^2`` (the
    sampled error of a delayed plant sees ``u[k]`` only at ``k + 1``).
    """
    nu = plant.Bu.shape[1]
    direct = np.linalg.norm(plant.Dzu) ** 2
    Cz, A, Bu = plant.Cz, plant.A, plant.Bu
    later = np.linalg.norm(Cz @ Bu) ** 2 + np.linalg.norm(Cz @ A @ Bu) ** 2
    return float((direct + later) / nu)


def h2_filter(plant: H2Plant) -> H2Filter:
    """The filter Riccati equation and the measurement update (module docstring, step 2).

    Raises
    ------
    numpy.linalg.LinAlgError
        When the filter Riccati equation has no stabilising solution.
    """
    A, B, Cy, Dy = plant.A, plant.B, plant.Cy, plant.Dy
    P = solve_discrete_are(A.T, Cy.T, B @ B.T, Dy @ Dy.T, s=B @ Dy.T)
    Psi = Cy @ P @ Cy.T + Dy @ Dy.T
    Lx = np.linalg.solve(Psi, Cy @ P).T  # P Cy^T Psi^-1 (Psi, P symmetric)
    Lw = np.linalg.solve(Psi, Dy).T  # Dy^T Psi^-1
    return H2Filter(P, Psi, Lx, Lw)


def solve_h2(plant: H2Plant, rho: float, filt: H2Filter | None = None) -> H2Solution:
    """The optimal controller of ``J = E|z|^2 + rho E|u|^2`` (module docstring, steps 1-3).

    Parameters
    ----------
    plant : H2Plant
    rho : float
        Control penalty (> 0 unless ``Dzu^T Dzu`` is positive definite).
    filt : H2Filter, optional
        :func:`h2_filter` of the plant, when already computed (it does not depend on the cost).

    Raises
    ------
    numpy.linalg.LinAlgError
        When a Riccati equation has no stabilising solution (plant not stabilisable or
        detectable through ``u`` and ``y``).
    """
    A, B, Bu = plant.A, plant.B, plant.Bu
    Cz, Dz, Dzu, Cy, Dy = plant.Cz, plant.Dz, plant.Dzu, plant.Cy, plant.Dy
    n, nw, nu = A.shape[0], B.shape[1], Bu.shape[1]
    f = filt if filt is not None else h2_filter(plant)
    # 1. full information
    Rc = Dzu.T @ Dzu + rho * np.eye(nu)
    X = solve_discrete_are(A, Bu, Cz.T @ Cz, Rc, s=Cz.T @ Dzu)
    V = Bu.T @ X @ Bu + Rc
    Kx = np.linalg.solve(V, Bu.T @ X @ A + Dzu.T @ Cz)
    Kw = np.linalg.solve(V, Bu.T @ X @ B + Dzu.T @ Dz)
    j_fi = np.trace(B.T @ X @ B + Dz.T @ Dz - Kw.T @ V @ Kw)
    # 2. the error of the filtered estimate of [x; w]
    M = np.vstack([f.P @ Cy.T, Dy.T])
    Sigma = np.zeros((n + nw, n + nw))
    Sigma[:n, :n] = f.P
    Sigma[n:, n:] = np.eye(nw)
    Sigma -= M @ np.linalg.solve(f.Psi, M.T)
    K = np.hstack([Kx, Kw])
    cost = float(j_fi + np.trace(K.T @ V @ K @ Sigma))
    # 3. the controller: xc = xh[k|k-1], nu = y - Cy xc, u = -Kx xc - Gn nu
    Gn = Kx @ f.Lx + Kw @ f.Lw
    Mg = A @ f.Lx + B @ f.Lw  # one-step predictor gain
    Ac = A - Mg @ Cy - Bu @ Kx + Bu @ Gn @ Cy
    Bc = Mg - Bu @ Gn
    Cc = -Kx + Gn @ Cy
    Dc = -Gn
    # the estimate is driven by the innovations only: xh+ = (A - Bu Kx) xh + (Mg - Bu Gn) nu
    Ex = Mg - Bu @ Gn
    Pi = solve_stein(A - Bu @ Kx, Ex @ f.Psi @ Ex.T)
    eu = float(np.trace(Kx @ Pi @ Kx.T) + np.trace(Gn @ f.Psi @ Gn.T))
    sol = H2Solution(plant, float(rho), 0.0, eu, cost, Ac, Bc, Cc, Dc, Kx, Gn, Pi, f)
    ez = sol.output_variance(Cz, Dz, Dzu)
    return replace(sol, error_variance=ez)


def h2_limit(plant: H2Plant, steps: Sequence[float] = RHO_STEPS) -> H2Limit:
    """``min E|z|^2`` over all causal controllers: :func:`solve_h2` for ``rho -> 0``.

    Parameters
    ----------
    plant : H2Plant
    steps : sequence of float
        Penalties relative to :func:`rho_scale`, largest first; the last one gives the limit.
    """
    scale = rho_scale(plant)
    f = h2_filter(plant)
    sols = tuple(solve_h2(plant, s * scale, f) for s in steps)
    return H2Limit(sols[-1].error_variance, sols, scale)
