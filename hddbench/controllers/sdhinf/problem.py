"""The discrete H-infinity problem of a lifted plant, and its assumptions (sb10dd (A1)-(A4)).

Building the problem is separate from solving it (python-control's ``augw`` / ``hinfsyn``
split): :class:`HinfProblem` holds the partitioned matrices, :func:`check_assumptions` raises
a :class:`~hddbench.errors.DesignError` naming the first assumption that fails, in words.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import svdvals

from ...core.lifting import LiftedPlant
from ...errors import DesignError

__all__ = ["HinfProblem", "check_assumptions", "with_accumulator"]

_RANK_RTOL = 1e-10
_CIRCLE_TOL = 1e-7


@dataclass(frozen=True)
class HinfProblem:
    """Partitioned discrete plant ``x+ = A x + B1 w + B2 u``, ``z = C1 x + D11 w + D12 u``,
    ``y = C2 x + D21 w + D22 u`` (time normalised to the sample period).

    The controller is in sb10dd's positive-feedback convention, ``u = K y``.
    """

    A: NDArray[np.float64]
    B1: NDArray[np.float64]
    B2: NDArray[np.float64]
    C1: NDArray[np.float64]
    D11: NDArray[np.float64]
    D12: NDArray[np.float64]
    C2: NDArray[np.float64]
    D21: NDArray[np.float64]
    D22: NDArray[np.float64]

    @classmethod
    def from_lifted(cls, lifted: LiftedPlant) -> HinfProblem:
        """The lifted plant of :func:`hddbench.core.lifting.lift_sampled_data` (``D22 = 0``)."""
        return cls(
            lifted.A, lifted.B1, lifted.B2, lifted.C1, lifted.D11, lifted.D12, lifted.C2,
            lifted.D21, np.zeros((lifted.C2.shape[0], lifted.B2.shape[1])),
        )

    @property
    def n(self) -> int:
        """State count."""
        return int(self.A.shape[0])

    @property
    def ncon(self) -> int:
        """Control inputs."""
        return int(self.B2.shape[1])

    @property
    def nmeas(self) -> int:
        """Measurements."""
        return int(self.C2.shape[0])

    def stacked(self) -> tuple[NDArray[np.float64], ...]:
        """``(A, B, C, D)`` with ``B = [B1 B2]``, ``C = [C1; C2]``, as sb10dd takes them."""
        B = np.hstack([self.B1, self.B2])
        C = np.vstack([self.C1, self.C2])
        D = np.block([[self.D11, self.D12], [self.D21, self.D22]])
        return self.A, B, C, D


def _mode_text(lam: complex) -> str:
    s = complex(np.log(lam)) if lam != 0 else complex(-np.inf)
    return f"z = {lam.real:.6g}{lam.imag:+.6g}j (s Ts = {s.real:.4g}{s.imag:+.4g}j)"


def _hint(lam: complex) -> str:
    if abs(lam - 1.0) < 1e-9:
        return (
            "; a weight pole at s = 0 (the servo integrator Qe/s) cannot be handled: use "
            "Qe/(s + eps) with eps Ts about 1e-3 to 1e-2 (SDHINF.md section 3)"
        )
    return ""


def _rank_deficient(M: NDArray[np.complex128]) -> bool:
    sv = svdvals(M)
    return bool(sv[-1] <= _RANK_RTOL * max(sv[0], 1.0))


def check_assumptions(problem: HinfProblem) -> None:
    """Check sb10dd's assumptions on the discrete problem; raise on the first that fails.

    (A1) ``(A, B2)`` stabilisable and ``(C2, A)`` detectable; (A2) ``D12`` full column rank and
    ``D21`` full row rank; (A3) ``[A - e^{jt} I, B2; C1, D12]`` full column rank and (A4)
    ``[A - e^{jt} I, B1; C2, D21]`` full row rank for every ``t`` (no invariant zeros on the
    unit circle).

    Raises
    ------
    DesignError
        Naming the assumption and the offending mode or matrix.
    """
    A, n = problem.A, problem.n
    eye = np.eye(n)
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - 1e-9:
            continue
        if _rank_deficient(np.hstack([A - lam * eye, problem.B2])):
            raise DesignError(
                f"(A1) the lifted plant is not stabilisable: mode {_mode_text(lam)} on or outside "
                f"the unit circle cannot be moved by the control u{_hint(lam)}"
            )
        if _rank_deficient(np.vstack([A - lam * eye, problem.C2])):
            raise DesignError(
                f"(A1) the lifted plant is not detectable: mode {_mode_text(lam)} on or outside "
                f"the unit circle is not seen by the measurement y{_hint(lam)}"
            )
    sv12 = svdvals(problem.D12)
    if sv12.size < problem.ncon or sv12[-1] <= _RANK_RTOL * max(sv12[0], 1.0):
        raise DesignError(
            "(A2) D12 does not have full column rank: the controlled output z does not penalise "
            "every hold value within its own period (raise the control penalty eta or effort "
            "above 0, on u as the controller puts it out)"
        )
    sv21 = svdvals(problem.D21)
    if sv21.size < problem.nmeas or sv21[-1] <= _RANK_RTOL * max(sv21[0], 1.0):
        raise DesignError(
            "(A2) D21 does not have full row rank: the measurement y has no direct noise "
            "(raise sensor_noise above 0)"
        )
    # (A3): zeros of (A, B2, C1, D12) = unobservable modes of (C1 - D12 D12^+ C1, A - B2 D12^+ C1).
    D12p = np.linalg.pinv(problem.D12)
    At = A - problem.B2 @ D12p @ problem.C1
    Ct = problem.C1 - problem.D12 @ D12p @ problem.C1
    for lam in np.linalg.eigvals(At):
        if abs(abs(lam) - 1.0) < _CIRCLE_TOL and _rank_deficient(np.vstack([At - lam * eye, Ct])):
            raise DesignError(
                f"(A3) the control-to-z map has an invariant zero on the unit circle at "
                f"{_mode_text(lam)}: some frequency of u is invisible in z"
            )
    D21p = np.linalg.pinv(problem.D21)
    At = A - problem.B1 @ D21p @ problem.C2
    Bt = problem.B1 - problem.B1 @ D21p @ problem.D21
    for lam in np.linalg.eigvals(At):
        if abs(abs(lam) - 1.0) < _CIRCLE_TOL and _rank_deficient(np.hstack([At - lam * eye, Bt])):
            raise DesignError(
                f"(A4) the w-to-y map has an invariant zero on the unit circle at "
                f"{_mode_text(lam)}: a mode on the unit circle is not excited by w"
            )


def with_accumulator(problem: HinfProblem, weight: float, noise: float) -> HinfProblem:
    """The problem with a servo accumulator ``q`` (SDHINF.md section 3, the alternative form).

    ``q[k+1] = q[k] + C2 xi[k]`` (the sampled error without its noise), penalised as
    ``z_q = weight q`` and measured as ``y_q = q + noise v_q``. The controller of the
    augmented problem reads ``[y; y_q]``; implemented with its own accumulator
    (:func:`~.design.with_integrator`) it has a pole at ``z = 1``: true integral action.

    Parameters
    ----------
    weight : float
        Cost per unit of ``q`` (time normalised to Ts: ``Qe Ts`` makes ``z_q`` the integral of
        the error weighted by ``Qe`` [1/s]).
    noise : float
        Weight of the accumulator's measurement noise (> 0: full row rank of ``D21``).
    """
    n, nw = problem.n, problem.B1.shape[1]
    nz, ny, nu = problem.C1.shape[0], problem.nmeas, problem.ncon
    A = np.block([[problem.A, np.zeros((n, ny))], [problem.C2, np.eye(ny)]])
    # q integrates the noise-free sampled error C2 xi: an accumulator driven by the measured
    # y itself (noise included) has its input known exactly, an invariant zero at z = 1 (A4).
    B1 = np.block([[problem.B1, np.zeros((n, ny))], [np.zeros((ny, nw + ny))]])
    B2 = np.vstack([problem.B2, problem.D22])
    C1 = np.block([[problem.C1, np.zeros((nz, ny))], [np.zeros((ny, n)), weight * np.eye(ny)]])
    D11 = np.block([[problem.D11, np.zeros((nz, ny))], [np.zeros((ny, nw + ny))]])
    D12 = np.vstack([problem.D12, np.zeros((ny, nu))])
    C2 = np.block([[problem.C2, np.zeros((ny, ny))], [np.zeros((ny, n)), np.eye(ny)]])
    D21 = np.block([[problem.D21, np.zeros((ny, ny))], [np.zeros((ny, nw)), noise * np.eye(ny)]])
    D22 = np.vstack([problem.D22, np.zeros((ny, nu))])
    return HinfProblem(A, B1, B2, C1, D11, D12, C2, D21, D22)
