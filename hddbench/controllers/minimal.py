"""Minimal realisation of a discrete state-space controller (any number of inputs and outputs).

A synthesis can return states that the controller's input never reaches (uncontrollable) or
that never reach its outputs (unobservable): the lifted sampled-data designer, for one, keeps a
copy of the plant-input samples that the input delay carries into the next period, and those
states cancel. They change no transfer function but inflate the order, the hold function's
dimension and every figure computed per state.

The reduction is python-control's ``StateSpace.minreal``, i.e. SLICOT's staircase algorithm
``TB01PD`` (through slycot) with its diagonal pre-balancing: orthogonal similarity steps, so
the retained part is computed in a numerically stable way, and the same code path that
python-control users get. It is preferred over a hand-written Kalman decomposition (which
needs explicit controllability/observability matrices, badly conditioned beyond a few states).

Tolerance: a state is removed when the staircase's rank decision calls it uncontrollable or
unobservable with reciprocal condition number below ``tol`` (relative to the balanced
``[A, B]`` and ``[A; C]``). :data:`MINREAL_TOL` = 1e-7 removes a mode whose coupling to the
output is 1e-9 of the others' or less and keeps one of 1e-5 or more, in any basis
(tests/test_minimal.py); 1e-9 was too tight for the lifted SD-H-inf controllers, whose weakly
observable directions made the staircase keep an exactly unobservable added mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MINREAL_TOL", "MinimalRealisation", "minimal_realisation"]

#: Default rank tolerance of the staircase reduction (relative, see the module docstring).
MINREAL_TOL = 1e-7


@dataclass(frozen=True)
class MinimalRealisation:
    """A minimal ``(A, B, C, D)`` and the order it came from."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    order_before: int
    tol: float

    @property
    def order(self) -> int:
        """States of the minimal realisation."""
        return int(self.A.shape[0])


def minimal_realisation(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, tol: float = MINREAL_TOL
) -> MinimalRealisation:
    """Remove the uncontrollable and unobservable states of ``x+ = A x + B u``, ``y = C x + D u``.

    Parameters
    ----------
    A, B, C, D : array_like
        ``A`` (n, n), ``B`` (n, m), ``C`` (p, n), ``D`` (p, m); any sample period (the
        reduction is the same in continuous and discrete time).
    tol : float
        Rank tolerance (see the module docstring), > 0.

    Returns
    -------
    MinimalRealisation
        Same transfer function, fewest states; ``D`` unchanged. A system without states is
        returned as it is.
    """
    import control

    if not tol > 0:
        raise ValueError(f"minimal-realisation tolerance must be > 0, got {tol}")
    A_ = np.atleast_2d(np.asarray(A, float))
    n = A_.shape[0] if A_.size else 0
    D_ = np.atleast_2d(np.asarray(D, float))
    p, m = D_.shape
    A_ = A_.reshape(n, n)
    B_ = np.asarray(B, float).reshape(n, m)
    C_ = np.asarray(C, float).reshape(p, n)
    if n == 0:
        return MinimalRealisation(A_, B_, C_, D_, 0, tol)
    red = control.ss(A_, B_, C_, D_, True).minreal(tol)
    return MinimalRealisation(
        np.asarray(red.A, float).reshape(red.nstates, red.nstates),
        np.asarray(red.B, float).reshape(red.nstates, m),
        np.asarray(red.C, float).reshape(p, red.nstates),
        D_.copy(),
        n,
        tol,
    )
