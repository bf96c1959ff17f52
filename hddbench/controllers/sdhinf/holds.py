"""The generalized hold read off the lifted controller, and its piecewise-constant implementations.

SDHINF.md section 4: with ``xhat[k] = [x_c[k]; y[k]]`` the lifted controller is Ohno & Hara's
eq. (2), ``xhat[k] = Ac xhat[k-1] + Bc y[k]``, ``u = H(t) xhat[k]``, with ``H`` constant on
each of the Nf fine cells: ``H_i = [Ck_i, Dk_i]``. Section 5 / the paper's section IV:
implementations hold the average of ``H`` over r segments (uniform, or non-uniform lengths
fitted by SLSQP under ``T_i >= T_min``, ``sum T_i = Ts``); their quality is
``sigma_max(M - Btilde Hc)`` (eqs. (7)-(10)) or the paper's ``J`` (eq. (6)).
All times are fractions of Ts.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from ...core.lifting import cell_exponential
from .synthesis import LiftedController

__all__ = [
    "hold_function",
    "segment_average_matrix",
    "average_hold",
    "hold_error_j",
    "HoldQuality",
    "fit_nonuniform_segments",
    "parse_implementation",
]

Objective = Literal["J", "sigma"]


def hold_function(K: LiftedController) -> NDArray[np.float64]:
    """``H`` (Nf x (n_k + 1)): row i is ``[Ck_i, Dk_i]``, the hold on cell i (SDHINF.md s. 4)."""
    return np.hstack([K.Ck, K.Dk])


def segment_average_matrix(
    cell_boundaries: ArrayLike, segments: ArrayLike
) -> NDArray[np.float64]:
    """``Wavg`` (r x Nf): ``Wavg[i, c] = |cell c intersect segment i| / T_i``.

    ``Wavg @ H`` is the average of a cell-wise constant ``H`` over each segment; continuous in
    the segment lengths, so SLSQP can move the boundaries through the cells.
    """
    cells = np.asarray(cell_boundaries, float)
    T = np.asarray(segments, float)
    b = np.concatenate([[0.0], np.cumsum(T)])
    lo = np.maximum(b[:-1, None], cells[None, :-1])
    hi = np.minimum(b[1:, None], cells[None, 1:])
    return np.clip(hi - lo, 0.0, None) / T[:, None]


def average_hold(
    H: NDArray[np.float64], cell_boundaries: ArrayLike, segments: ArrayLike
) -> NDArray[np.float64]:
    """``Hc`` (r x nh): the segment averages of ``H`` (SDHINF.md section 5)."""
    return segment_average_matrix(cell_boundaries, segments) @ H


def hold_error_j(
    H: NDArray[np.float64], cell_boundaries: ArrayLike, segments: ArrayLike
) -> float:
    """The paper's eq. (6): ``J = sum_i int_{t_{i-1}}^{t_i} ||H(t) - Htilde_i|| dt`` [Ts]."""
    cells = np.asarray(cell_boundaries, float)
    T = np.asarray(segments, float)
    b = np.concatenate([[0.0], np.cumsum(T)])
    overlap = np.clip(
        np.minimum(b[1:, None], cells[None, 1:]) - np.maximum(b[:-1, None], cells[None, :-1]),
        0.0,
        None,
    )
    Hc = (overlap / T[:, None]) @ H
    dist = np.linalg.norm(H[None, :, :] - Hc[:, None, :], axis=2)
    return float(np.sum(overlap * dist))


class HoldQuality:
    """``sigma_max(M - Btilde Hc)`` of the paper's eqs. (7)-(10) for one plant and hold.

    ``M = int_0^1 e^{A (1 - t)} B H(t) dt`` (a sum over the fine cells) and
    ``Btilde_i = e^{A (1 - t_i)} int_{t_{i-1}}^{t_i} e^{A (t_i - s)} B ds``, with the plant
    ``(A, B)`` in time normalised to Ts = 1 (no delay, as in the paper).

    Parameters
    ----------
    A, B : ndarray
        Plant state matrix [1/s] and input matrix, physical time.
    period : float
        Ts [s].
    H : ndarray (Nf, nh)
        Cell-wise hold function.
    cell_boundaries : sequence of float
        The Nf cells (fractions of Ts).
    """

    def __init__(
        self,
        A: NDArray[np.float64],
        B: NDArray[np.float64],
        period: float,
        H: NDArray[np.float64],
        cell_boundaries: ArrayLike,
    ) -> None:
        self.A = np.asarray(A, float) * period
        self.B = np.asarray(B, float).reshape(self.A.shape[0], -1) * period
        self.H = np.asarray(H, float)
        self.cells = np.asarray(cell_boundaries, float)
        self.M = sum(
            self._btilde(a, b) @ self.H[c : c + 1]
            for c, (a, b) in enumerate(zip(self.cells[:-1], self.cells[1:], strict=True))
        )

    def _btilde(self, t0: float, t1: float) -> NDArray[np.float64]:
        Phi_end, _ = cell_exponential(self.A, self.B, 1.0 - t1)
        _, Gam = cell_exponential(self.A, self.B, t1 - t0)
        return Phi_end @ Gam

    def sigma_max(self, segments: ArrayLike) -> float:
        """``sigma_max(M - Btilde Hc)`` for the segment lengths ``segments`` (fractions of Ts)."""
        T = np.asarray(segments, float)
        b = np.concatenate([[0.0], np.cumsum(T)])
        b[-1] = 1.0
        Hc = average_hold(self.H, self.cells, T)
        Bt = sum(self._btilde(b[i], b[i + 1]) @ Hc[i : i + 1] for i in range(T.size))
        return float(np.linalg.norm(self.M - Bt, 2))


def fit_nonuniform_segments(
    r: int,
    objective: Objective,
    H: NDArray[np.float64],
    cell_boundaries: ArrayLike,
    quality: HoldQuality | None = None,
    min_segment: float = 0.05,
) -> tuple[float, ...]:
    """Segment lengths ``T_1..T_r`` (fractions of Ts) minimising ``J`` or ``sigma_max``.

    SLSQP under ``T_i >= min_segment`` and ``sum T_i = 1`` (the paper's section IV.B), from
    the uniform split and from r starts with one long segment; the best local optimum wins.
    """
    if r * min_segment > 1.0 + 1e-12:
        raise ValueError(f"{r} segments of at least {min_segment} Ts do not fit in one period")
    if objective == "sigma" and quality is None:
        raise ValueError("the sigma objective needs a HoldQuality")

    def cost(T: NDArray[np.float64]) -> float:
        T = np.clip(T, 1e-9, None)
        T = T / T.sum()
        if objective == "J":
            return hold_error_j(H, cell_boundaries, T)
        return quality.sigma_max(T)  # type: ignore[union-attr]

    starts = [np.full(r, 1.0 / r)]
    for i in range(r):
        x0 = np.full(r, min_segment + 0.5 * (1.0 - r * min_segment) / max(r - 1, 1))
        x0[i] = 0.0
        x0[i] = 1.0 - x0.sum()
        starts.append(x0)
    best: tuple[float, NDArray[np.float64]] | None = None
    cons = [{"type": "eq", "fun": lambda T: np.sum(T) - 1.0, "jac": lambda T: np.ones_like(T)}]
    for x0 in starts:
        res = minimize(
            cost, x0, method="SLSQP", bounds=[(min_segment, 1.0)] * r, constraints=cons,
            options={"ftol": 1e-10, "maxiter": 200},
        )
        T = np.clip(res.x, min_segment, None)
        T = T / T.sum()
        f = cost(T)
        if best is None or f < best[0] - 1e-12:
            best = (f, T)
    assert best is not None
    return tuple(float(t) for t in best[1])


def parse_implementation(name: str, cells: int) -> tuple[str, int]:
    """``("ghf", Nf)``, ``("uniform", r)``, ``("nonuniform", r)`` or ``("single-rate", 1)``.

    Raises
    ------
    ValueError
        For any other name.
    """
    if name == "ghf":
        return "ghf", cells
    if name == "single-rate":
        return "single-rate", 1
    kind, _, r = name.partition("-")
    if kind in ("uniform", "nonuniform") and r.isdigit() and int(r) >= 1:
        return kind, int(r)
    raise ValueError(
        f"unknown implementation '{name}' (allowed: ghf, single-rate, uniform-<r>, "
        "nonuniform-<r>)"
    )
