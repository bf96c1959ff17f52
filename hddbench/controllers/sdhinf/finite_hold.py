"""A finite-dimensional generalized hold ``H(t) = Cc e^{Dc t} Bc`` (Ohno & Hara, eq. (7)).

The paper's hold is finite-dimensional: the controller puts out one vector ``v[k]`` per
period and the hold generates ``u(k Ts + t) = Cc e^{Dc t} Bc v[k]`` for ``t in [0, Ts)``, as
the Sampled-Data Control toolbox represents a generalized hold (a state-space system reset
every period); the quality matrix of its eq. (7) is ``M = [I 0] exp([[A, B2 Cc], [0, Dc]] Ts)
[0; I]``. Here time is normalised to Ts (``t`` in [0, 1), ``Dc`` in units of 1/Ts).

The synthesis over such a hold (:func:`~.design._design` with ``hold_basis``) restricts the
fast hold of the lifted problem to the span of the hold's functions: with ``S`` (Nf x m) the
functions' averages over the Nf cells, the lifted control matrices become ``B2 S`` and
``D12 S`` and the discrete H-infinity synthesis chooses ``v`` (m values per period) instead
of Nf free cell values. ``S`` is exact (:func:`FiniteHold.cell_averages`: one block
exponential per cell), the lifting's approximation is the one of every design here: the hold
is piecewise constant on the Nf cells (its cell averages).

Bases (``kind``), of order ``n_h`` (the size of ``Dc``):

- ``polynomial``: ``Dc`` the nilpotent shift, ``Cc = e_1``: the polynomials of degree < n_h
  (``n_h = 1`` is the zero-order hold, single rate);
- ``adjoint``: ``Dc = -A^T``, ``Cc = B2^T`` of the generalised plant (normalised): the
  functions ``B2^T e^{A^T (1 - t)}`` in which the least-effort control over one period lies;
- ``hamiltonian``: ``Dc`` the Hamiltonian of the continuous LQ problem with the generalised
  plant's ``(A, B2, C1, D12)`` (order 2n) and ``Cc = -R^-1 [D12^T C1, B2^T]``, ``R = D12^T
  D12``: the structure of the optimal generalized hold (Kabamba 1987; Sun, Nagpal and
  Khargonekar 1993, the paper's refs. [8], [9]), with the H-infinity term dropped (gamma to
  infinity) and the input delay ignored, as a basis;
- ``matrix``: ``Dc`` and ``Cc`` given.

The functions are made L2-orthonormal on [0, 1) and those below ``rank_rtol`` of the largest
dropped (``Bc`` carries both), so that ``D12 S`` keeps full column rank; ``order`` of the
``adjoint`` and ``hamiltonian`` bases keeps only that many leading functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm, schur, solve_sylvester

from ...core.lifting import SampledDataPlant, cell_exponential
from ...errors import DesignError

__all__ = ["FiniteHold", "polynomial_hold", "adjoint_hold", "hamiltonian_hold", "finite_hold"]

#: Relative singular-value threshold below which a hold function counts as dependent.
RANK_RTOL = 1e-9


@dataclass(frozen=True)
class FiniteHold:
    """``H(t) = Cc e^{Dc t} Bc`` on ``t in [0, 1)`` (time normalised to Ts).

    The last ``reverse`` states of ``Dc`` (a block of it, decoupled from the others) are
    anchored at the period's end: their functions are ``Cc_r e^{Dc_r (t - 1)} Bc_r``, i.e.
    ``Bc`` of those rows is taken times ``e^{-Dc_r}``. A Hamiltonian's antistable modes are
    evaluated so, backward from t = 1, where ``e^{Dc t}`` itself would overflow (``Dc``
    eigenvalues of a few hundred per Ts).

    Attributes
    ----------
    Dc : ndarray (n_h, n_h)
        Hold dynamics [1/Ts].
    Cc : ndarray (1, n_h)
    Bc : ndarray (n_h, m)
        Maps the controller's m outputs per period to the hold's initial state (for the
        reverse block: to its state at t = 1).
    kind : str
        The basis it was built from.
    reverse : int
        Size of the trailing block anchored at t = 1 (0: none).
    """

    Dc: NDArray[np.float64]
    Cc: NDArray[np.float64]
    Bc: NDArray[np.float64]
    kind: str = "matrix"
    reverse: int = 0

    @property
    def order(self) -> int:
        """n_h, the size of ``Dc``."""
        return int(self.Dc.shape[0])

    @property
    def outputs(self) -> int:
        """m, the values the controller puts out per period."""
        return int(self.Bc.shape[1])

    def cell_averages(self, boundaries: ArrayLike) -> NDArray[np.float64]:
        """``S`` (Nf x m): ``S[i] = (1 / tau_i) int_{cell i} H(t) dt``, exactly.

        On cell ``[a, a + tau)``: ``Cc e^{Dc a} Gamma(tau) Bc / tau`` with ``Gamma(tau) =
        int_0^tau e^{Dc s} ds`` from one block exponential (``a - 1`` in place of ``a`` for the
        reverse block).
        """
        b = np.asarray(boundaries, float)
        f = self.order - self.reverse
        blocks = [(slice(0, f), 0.0), (slice(f, self.order), 1.0)]
        rows = []
        for a, c in zip(b[:-1], b[1:], strict=True):
            tau = float(c - a)
            row = np.zeros((1, self.outputs))
            for sl, anchor in blocks:
                D = self.Dc[sl, sl]
                if D.size == 0:
                    continue
                _, gamma = cell_exponential(D, np.eye(D.shape[0]), tau)
                row += self.Cc[:, sl] @ expm(D * (a - anchor)) @ gamma @ self.Bc[sl] / tau
            rows.append(row)
        return np.vstack(rows)


def _orthonormal(hold: FiniteHold, keep: int | None, cells: int = 128) -> FiniteHold:
    """The same span with L2-orthonormal functions, dependent ones dropped (module docstring).

    The Gram matrix of the functions is taken on ``cells`` uniform cells (their averages):
    the orthonormalisation only has to be well conditioned, not exact.
    """
    S = hold.cell_averages(np.linspace(0.0, 1.0, cells + 1)) / np.sqrt(cells)
    _, sv, vt = np.linalg.svd(S, full_matrices=False)
    rank = int(np.sum(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
    if keep is not None:
        rank = min(rank, keep)
    if rank == 0:
        raise DesignError("the hold basis has no nonzero function on [0, Ts)")
    Bc = hold.Bc @ vt[:rank].T / sv[:rank]
    return FiniteHold(hold.Dc, hold.Cc, Bc, hold.kind, hold.reverse)


def polynomial_hold(order: int) -> FiniteHold:
    """Polynomials of degree < ``order`` on [0, 1): ``Dc`` the shift, ``Cc = e_1``."""
    Dc = np.diag(np.ones(order - 1), 1)
    Cc = np.zeros((1, order))
    Cc[0, 0] = 1.0
    return _orthonormal(FiniteHold(Dc, Cc, np.eye(order), "polynomial"), None)


def _normalised(plant: SampledDataPlant, period: float) -> tuple[NDArray[np.float64], ...]:
    return (np.asarray(plant.A, float) * period, np.asarray(plant.B2, float) * period,
            np.asarray(plant.C1, float), np.asarray(plant.D12, float))


def adjoint_hold(plant: SampledDataPlant, period: float, order: int | None) -> FiniteHold:
    """``B2^T e^{A^T (1 - t)}``: ``Dc = -A^T``, ``Cc = B2^T``, ``Bc = e^{A^T}`` (normalised)."""
    A, B2, _, _ = _normalised(plant, period)
    return _orthonormal(FiniteHold(-A.T, B2.T, expm(A.T), "adjoint"), order)


def hamiltonian_hold(plant: SampledDataPlant, period: float, order: int | None) -> FiniteHold:
    """The LQ Hamiltonian of ``(A, B2, C1, D12)`` (module docstring), order 2n."""
    A, B2, C1, D12 = _normalised(plant, period)
    R = float((D12.T @ D12)[0, 0])
    if R <= 0.0:
        raise DesignError("the hamiltonian hold basis needs a control penalty (D12 != 0)")
    Ar = A - B2 @ (D12.T @ C1) / R
    Q = C1.T @ (np.eye(C1.shape[0]) - D12 @ D12.T / R) @ C1
    ham = np.block([[Ar, -B2 @ B2.T / R], [-Q, -Ar.T]])
    Dc, T, nf = _split_stable(ham)
    Cc = -np.hstack([D12.T @ C1, B2.T]) / R @ T
    return _orthonormal(FiniteHold(Dc, Cc, np.eye(Dc.shape[0]), "hamiltonian",
                                   Dc.shape[0] - nf), order)


#: Modes growing faster than e^{t} over the period [1/Ts] are anchored at its end.
_REVERSE_ABOVE = 1.0


def _split_stable(D: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """``T^-1 D T = blockdiag(D_f, D_r)``: ``D_r`` the modes with Re > 1 (per Ts), ``D_f`` the
    others; by an ordered real Schur form and a Sylvester solve.

    The margin keeps a cluster of near-zero modes (a double integrator's Jordan block, split by
    round-off into +-(eps |D|)^(1/4)) in one block: the Sylvester equation needs well separated
    spectra.
    """
    Tm, Z, nf = schur(D, output="real", sort=lambda re, im: re <= _REVERSE_ABOVE)
    n = D.shape[0]
    X = solve_sylvester(Tm[:nf, :nf], -Tm[nf:, nf:], -Tm[:nf, nf:])
    P = np.eye(n)
    P[:nf, nf:] = X  # blockdiag = P^-1 Tm P
    T = Z @ P
    Db = np.linalg.solve(T, D @ T)
    Db[:nf, nf:] = 0.0
    Db[nf:, :nf] = 0.0
    return Db, T, int(nf)


def finite_hold(kind: str, order: int | None, plant: SampledDataPlant, period: float,
                dc: ArrayLike | None = None, cc: ArrayLike | None = None) -> FiniteHold:
    """The hold of a ``hold_basis`` config (module docstring).

    Raises
    ------
    DesignError
        An empty basis, or a matrix hold whose shapes do not match.
    """
    if kind == "polynomial":
        if order is None:
            raise DesignError("a polynomial hold basis needs its order")
        return polynomial_hold(order)
    if kind == "adjoint":
        return adjoint_hold(plant, period, order)
    if kind == "hamiltonian":
        return hamiltonian_hold(plant, period, order)
    Dc = np.atleast_2d(np.asarray(dc, float))
    Cc = np.atleast_2d(np.asarray(cc, float))
    if Dc.shape[0] != Dc.shape[1] or Cc.shape != (1, Dc.shape[0]):
        raise DesignError(f"hold_basis: dc must be square (n_h x n_h) and cc 1 x n_h, got "
                          f"dc {Dc.shape} and cc {Cc.shape}")
    return _orthonormal(FiniteHold(Dc, Cc, np.eye(Dc.shape[0]), "matrix"), order)
