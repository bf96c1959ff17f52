"""Exact sub-interval discretisation of a continuous plant over one sample period.

One implementation, used by the simulator, the loop analysis and the sampled-data designer.

A plant ``x' = A x + B v(t - Td)``, ``y = C x`` driven by a signal ``v`` that is piecewise
constant on fixed fractions of every period Ts is, at the period boundaries, the discrete
system (the delay ``Td = q Ts + delta``, ``0 <= delta < Ts``, makes it read two periods back)

    x[k+1] = Phi x[k] + sum_lag G[lag] v[k - lag]           lag in {q, q + 1}

and the output at intersample instants ``k Ts + t_i`` is

    y(k Ts + t_i) = Cg[i] x[k] + sum_lag Dg[lag][i] v[k - lag].

Each sub-interval of length tau uses ``expm([[A, B], [0, 0]] tau) = [[Phi_tau, Gamma_tau], [0, I]]``
(Van Loan's block form; no Pade, no Euler).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "cell_exponential",
    "PeriodDiscretisation",
    "discretise_period",
    "merge_boundaries",
]

_BOUNDARY_TOL = 1e-12


def cell_exponential(
    A: NDArray[np.float64], B: NDArray[np.float64], tau: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``Phi = e^{A tau}`` and ``Gamma = int_0^tau e^{A s} ds B`` from one block exponential."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    from scipy.linalg import expm  # deferred: a loop read from a cache loads no scipy

    E = expm(M * tau)
    return E[:n, :n], E[:n, n:]


def merge_boundaries(*fraction_sets: ArrayLike) -> NDArray[np.float64]:
    """Sorted union of boundary fractions in [0, 1], merging points closer than 1e-12."""
    pts = np.sort(np.concatenate([np.asarray(s, float) for s in fraction_sets] + [[0.0, 1.0]]))
    pts = np.clip(pts, 0.0, 1.0)
    keep = [pts[0]]
    for p in pts[1:]:
        if p - keep[-1] > _BOUNDARY_TOL:
            keep.append(p)
    keep[-1] = 1.0
    if keep[0] != 0.0:
        keep[0] = 0.0
    return np.asarray(keep)


@dataclass(frozen=True)
class PeriodDiscretisation:
    """A plant sampled at Ts with a piecewise-constant, delayed input (see module docstring).

    Attributes
    ----------
    Phi : ndarray (n, n)
        ``e^{A Ts}``.
    input_maps : dict[int, ndarray (n, p m)]
        ``G[lag]``: the effect of the input segments of period ``k - lag`` on ``x[k+1]``;
        column ``a m + j`` is input ``a`` (column a of B) on segment ``j``.
    grid : ndarray (g,)
        Intersample instants as fractions of Ts, starting with 0.
    grid_state : ndarray (g, n)
        ``Cg``: output at each grid instant from ``x[k]``.
    grid_inputs : dict[int, ndarray (g, p m)]
        ``Dg[lag]``: output at each grid instant from the segments of period ``k - lag``.
    input_boundaries : ndarray (m + 1,)
        The input segment boundaries (fractions of Ts) the maps refer to.
    """

    Phi: NDArray[np.float64]
    input_maps: dict[int, NDArray[np.float64]]
    grid: NDArray[np.float64]
    grid_state: NDArray[np.float64]
    grid_inputs: dict[int, NDArray[np.float64]]
    input_boundaries: NDArray[np.float64]

    @property
    def lags(self) -> list[int]:
        """Input lags (in periods) present, ascending."""
        return sorted(self.input_maps)


def discretise_period(
    A: NDArray[np.float64],
    B: NDArray[np.float64],
    C: NDArray[np.float64],
    delay: float | Sequence[float],
    period: float,
    input_boundaries: ArrayLike,
    grid: ArrayLike = (0.0,),
) -> PeriodDiscretisation:
    """Exact period map of a delayed plant under piecewise-constant inputs.

    Every input (column of ``B``) is constant on the same segments; each may have its own
    delay.  A single-input plant is the one-column case.

    Parameters
    ----------
    A, B, C : ndarray
        Continuous plant, ``B`` (n, p) [state / input unit], ``C`` (q, n).
    delay : float or sequence of float
        Input delay Td >= 0 [s] of every input, or one per column of ``B`` (any length; whole
        periods become lags).
    period : float
        Ts [s].
    input_boundaries : sequence of float
        ``[0, b_1, ..., 1]``: the input ``v`` is constant on ``[b_{j-1}, b_j) Ts`` in every period.
    grid : sequence of float
        Intersample instants in [0, 1) (fractions of Ts) at which to read the output.

    Returns
    -------
    PeriodDiscretisation
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    C = np.atleast_2d(np.asarray(C, float))
    n_in = B.shape[1]
    if isinstance(delay, (int, float, np.floating)):
        delays = [float(delay)] * n_in
    else:
        delays = [float(d) for d in delay]
    if len(delays) != n_in:
        raise ValueError(f"{len(delays)} input delays for {n_in} inputs")
    if any(d < 0 for d in delays):
        raise ValueError(f"input delay must be >= 0 s, got {min(delays)}")
    n = A.shape[0]
    bounds = np.asarray(input_boundaries, float)
    m = bounds.size - 1
    grid_arr = np.asarray(grid, float)
    if np.any(grid_arr < 0) or np.any(grid_arr >= 1):
        raise ValueError("intersample grid points must lie in [0, 1) (fractions of Ts)")
    shifted_sets = []
    lags_set: set[int] = set()
    for d in delays:
        q, delta = divmod(d / period, 1.0)
        q = int(round(q))
        if delta > 1.0 - _BOUNDARY_TOL:
            q, delta = q + 1, 0.0
        # Breakpoints of the delayed input within [0, 1): each boundary shifted by delta.
        shifted_sets.append(np.mod(bounds + delta, 1.0))
        lags_set.update([q] if delta < _BOUNDARY_TOL else [q, q + 1])
    cuts = merge_boundaries(*shifted_sets, grid_arr)
    lags = sorted(lags_set)
    # Forward sweep: state at each cut as affine map of x[k] and inputs.
    Px = np.eye(n)  # x(t) = Px x[k] + sum_lag Pv[lag] v[k - lag]
    Pv = {lag: np.zeros((n, n_in * m)) for lag in lags}
    at_cut: dict[float, tuple[NDArray[np.float64], dict[int, NDArray[np.float64]]]] = {
        0.0: (Px.copy(), {k: v.copy() for k, v in Pv.items()})
    }
    cache: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        tau = (b - a) * period
        key = round(b - a, 15)
        if key not in cache:
            cache[key] = cell_exponential(A, B, tau)
        Phi_c, Gam_c = cache[key]
        Px = Phi_c @ Px
        for k in Pv:
            Pv[k] = Phi_c @ Pv[k]
        for i_in, d in enumerate(delays):
            # Source time of the delayed input at the midpoint, relative to this period's start.
            s = 0.5 * (a + b) - d / period
            src_period = int(np.floor(s))
            lag = -src_period
            frac = s - src_period
            seg = int(np.searchsorted(bounds, frac, side="right") - 1)
            seg = min(max(seg, 0), m - 1)
            Pv[lag][:, i_in * m + seg] += Gam_c[:, i_in]
        at_cut[float(b)] = (Px.copy(), {k: v.copy() for k, v in Pv.items()})
    Phi = Px
    G = Pv
    g = grid_arr.size
    p = C.shape[0]
    grid_state = np.zeros((g * p, n))
    grid_inputs = {lag: np.zeros((g * p, n_in * m)) for lag in lags}
    cut_keys = np.asarray(sorted(at_cut))
    for i, t in enumerate(grid_arr):
        j = int(np.argmin(np.abs(cut_keys - t)))
        Pxi, Pvi = at_cut[float(cut_keys[j])]
        grid_state[i * p : (i + 1) * p] = C @ Pxi
        for lag in lags:
            grid_inputs[lag][i * p : (i + 1) * p] = C @ Pvi[lag]
    return PeriodDiscretisation(Phi, G, grid_arr, grid_state, grid_inputs, bounds)


# =============================================================================================
# Sampled-data H-infinity lifting (fast-sample / fast-hold cells, exact Van Loan intersample cost)
# Owned by the sampled-data designer; uses cell_exponential above.
# =============================================================================================

__all__ += [
    "SampledDataPlant",
    "LiftedPlant",
    "uniform_boundaries",
    "hold_selection",
    "cell_cost_gram",
    "lift_sampled_data",
    "lifted_cost",
]


def uniform_boundaries(count: int) -> NDArray[np.float64]:
    """``[0, 1/count, ..., 1]``: boundaries of ``count`` equal cells (fractions of Ts)."""
    if count < 1:
        raise ValueError(f"need at least one cell, got {count}")
    b = np.arange(count + 1) / count
    b[-1] = 1.0
    return b


def _segment_of(boundaries: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.intp]:
    """Index of the segment of ``boundaries`` containing each instant ``t`` (fractions of Ts)."""
    idx = np.searchsorted(boundaries, t, side="right") - 1
    return np.clip(idx, 0, boundaries.size - 2).astype(np.intp)


def hold_selection(
    cell_boundaries: ArrayLike, hold_boundaries: ArrayLike
) -> NDArray[np.float64]:
    """0/1 matrix ``S`` with ``u_cell = S u_hold`` (SDHINF.md section 1, "hold selection").

    Parameters
    ----------
    cell_boundaries : sequence of float
        ``[0, ..., 1]``: the cells (fractions of Ts). Every hold boundary must be one of them.
    hold_boundaries : sequence of float
        ``[0, t_1, ..., 1]``: the r hold segments (fractions of Ts), uniform or not.

    Returns
    -------
    ndarray (n_cells, r)
        Row j has a single 1 in the column of the hold segment that covers cell j.
    """
    cells = np.asarray(cell_boundaries, float)
    hold = np.asarray(hold_boundaries, float)
    missing = [h for h in hold if np.min(np.abs(cells - h)) > 1e-9]
    if missing:
        raise ValueError(
            f"hold boundary {missing[0]:.6g} Ts is not a cell boundary: refine the cells with "
            "merge_boundaries(cells, hold)"
        )
    mid = 0.5 * (cells[:-1] + cells[1:])
    S = np.zeros((mid.size, hold.size - 1))
    S[np.arange(mid.size), _segment_of(hold, mid)] = 1.0
    return S


def cell_cost_gram(
    A: NDArray[np.float64],
    B: NDArray[np.float64],
    C: NDArray[np.float64],
    D: NDArray[np.float64],
    tau: float,
) -> NDArray[np.float64]:
    """Exact cost Gram of one cell with constant input (Van Loan; SDHINF.md section 1).

    For ``x' = A x + B v``, ``z = C x + D v`` with ``v`` constant over ``[0, tau)``,
    ``int_0^tau |z|^2 dt = [x0; v]^T Q [x0; v]`` with
    ``Q = int_0^tau e^{Abar^T s} Cbar^T Cbar e^{Abar s} ds``, ``Abar = [[A, B], [0, 0]]``,
    ``Cbar = [C, D]``, read off ``expm([[-Abar^T, Cbar^T Cbar], [0, Abar]] tau)`` as
    ``F22^T F12``.

    Returns
    -------
    ndarray (n + m, n + m)
        Symmetric positive semidefinite ``Q``.
    """
    n, m = B.shape
    N = n + m
    Abar = np.zeros((N, N))
    Abar[:n, :n] = A
    Abar[:n, n:] = B
    Cbar = np.hstack([C, D])
    H = np.zeros((2 * N, 2 * N))
    H[:N, :N] = -Abar.T
    H[:N, N:] = Cbar.T @ Cbar
    H[N:, N:] = Abar
    from scipy.linalg import expm  # deferred: a loop read from a cache loads no scipy

    F = expm(H * tau)
    Q = F[N:, N:].T @ F[:N, N:]
    return 0.5 * (Q + Q.T)


def _factor_gram(Q: NDArray[np.float64], rtol: float = 1e-13) -> NDArray[np.float64]:
    """``L`` with ``L^T L = Q`` (eigh, null directions dropped)."""
    lam, U = np.linalg.eigh(Q)
    top = max(float(lam[-1]), 0.0)
    keep = lam > rtol * top if top > 0 else np.zeros(lam.shape, bool)
    return np.sqrt(lam[keep])[:, None] * U[:, keep].T


@dataclass(frozen=True)
class SampledDataPlant:
    """Continuous generalised plant of a sampled-data problem (physical time, seconds).

    ``x' = A x + B1 w + B2 u(t - delay)``, ``z = C1 x + D11 w + D12 u(t)``,
    ``y[k] = C2 x(k Ts) + sensor_noise * v[k]``. The control ``u`` is SISO [plant input unit];
    only the path into the states is delayed (the penalty ``D12 u`` sees the controller output).

    Attributes
    ----------
    A, B1, B2, C1, D11, D12, C2 : ndarray
        ``B2`` is (n, 1), ``C2`` is (1, n).
    delay : float
        Plant input delay Td [s], ``0 <= Td < Ts``.
    sensor_noise : float
        Weight ``sigma`` of the discrete measurement noise ``v`` (time normalised to Ts = 1);
        it keeps the lifted ``D21`` of full row rank.
    cost_sees_delay : bool
        The penalty ``D12 u`` acts on the delayed input ``u(t - delay)`` (default: on ``u(t)``).
    """

    A: NDArray[np.float64]
    B1: NDArray[np.float64]
    B2: NDArray[np.float64]
    C1: NDArray[np.float64]
    D11: NDArray[np.float64]
    D12: NDArray[np.float64]
    C2: NDArray[np.float64]
    delay: float = 0.0
    sensor_noise: float = 1e-2
    cost_sees_delay: bool = False

    @property
    def order(self) -> int:
        """Number of continuous states n."""
        return int(self.A.shape[0])


@dataclass(frozen=True)
class LiftedPlant:
    """The lifted discrete generalised plant at Ts (time normalised to Ts = 1).

    State ``xi[k] = [x(k Ts); u_spill[k-1]]`` (the hold values of the previous period that the
    input delay carries into this one), input ``[W[k]; v[k]]`` (fast-sampled ``w``, scaled so
    that ``|W|^2 = int |w|^2 dt`` over the period, plus the discrete noise) and ``u[k]`` (the r
    hold values), output ``Z[k]`` with ``|Z|^2 = int_period |z|^2 dt`` exactly, and ``y[k]``:

        xi+ = A xi + B1 [W; v] + B2 u,   Z = C1 xi + D11 [W; v] + D12 u,   y = C2 xi + D21 [W; v]

    Attributes
    ----------
    A, B1, B2, C1, D11, D12, C2, D21 : ndarray
        Partitioned matrices (``D22 = 0``).
    cells : ndarray
        Integration sub-cell boundaries (fractions of Ts): union of w cells, hold boundaries
        and hold boundaries shifted by the delay.
    w_boundaries, hold_boundaries : ndarray
        The fast-sampled ``w`` cells and the r hold segments (fractions of Ts).
    selection : ndarray (n_sub, r)
        ``S``: the hold segment active on each sub-cell (undelayed).
    spill : tuple of int
        Hold segments of period k-1 that reach the plant in period k (state entries).
    n_continuous, n_w : int
        Continuous state count and continuous ``w`` channels.
    """

    A: NDArray[np.float64]
    B1: NDArray[np.float64]
    B2: NDArray[np.float64]
    C1: NDArray[np.float64]
    D11: NDArray[np.float64]
    D12: NDArray[np.float64]
    C2: NDArray[np.float64]
    D21: NDArray[np.float64]
    cells: NDArray[np.float64]
    w_boundaries: NDArray[np.float64]
    hold_boundaries: NDArray[np.float64]
    selection: NDArray[np.float64]
    spill: tuple[int, ...]
    n_continuous: int
    n_w: int

    @property
    def order(self) -> int:
        """Lifted state count ``n + len(spill)``."""
        return int(self.A.shape[0])


def lift_sampled_data(
    plant: SampledDataPlant,
    period: float,
    w_boundaries: ArrayLike,
    hold_boundaries: ArrayLike,
    compress: bool = True,
) -> LiftedPlant:
    """Fast-sample / fast-hold lifting with the exact intersample cost (SDHINF.md section 1).

    Parameters
    ----------
    plant : SampledDataPlant
        Continuous generalised plant [s]; its input delay must satisfy ``0 <= Td < Ts``.
    period : float
        Ts [s]. Time is normalised to Ts = 1 inside (``A Ts``, ``B Ts``).
    w_boundaries : sequence of float
        ``[0, ..., 1]``: cells on which ``w`` is constant (any lengths, fractions of Ts).
    hold_boundaries : sequence of float
        ``[0, t_1, ..., 1]``: the r hold segments of the control (any lengths).
    compress : bool
        Replace the stacked cell outputs by the R factor of a thin QR (only the Gram of
        ``[C1 D11 D12]`` matters); ``|Z|`` is unchanged.

    Returns
    -------
    LiftedPlant
    """
    n = plant.order
    nw = plant.B1.shape[1]
    if plant.B2.shape != (n, 1):
        raise ValueError(f"B2 must be ({n}, 1) (one plant input), got {plant.B2.shape}")
    delta = plant.delay / period
    if not 0.0 <= delta < 1.0 - _BOUNDARY_TOL:
        raise ValueError(
            f"input delay {plant.delay:.6g} s must satisfy 0 <= Td < Ts = {period:.6g} s"
        )
    wb = merge_boundaries(w_boundaries)
    hb = merge_boundaries(hold_boundaries)
    r = hb.size - 1
    cuts = merge_boundaries(wb, hb, np.mod(hb + delta, 1.0))
    mid = 0.5 * (cuts[:-1] + cuts[1:])
    n_sub = mid.size
    w_of = _segment_of(wb, mid)
    w_len = np.diff(wb)
    now_of = _segment_of(hb, mid)
    src = mid - delta
    prev = src < 0.0
    src_of = _segment_of(hb, np.where(prev, src + 1.0, src))
    spill = tuple(sorted({int(i) for i in src_of[prev]}))
    ns = len(spill)
    n_wc = wb.size - 1
    # Columns of xi_full = [x (n), u_spill (ns), W (nw * n_wc), v (1), u (r)].
    ix, isp = 0, n
    iW = n + ns
    iv = iW + nw * n_wc
    iu = iv + 1
    N = iu + r
    A_n = np.asarray(plant.A, float) * period
    B2_n = np.asarray(plant.B2, float) * period
    B1_n = np.asarray(plant.B1, float) * period
    C1 = np.asarray(plant.C1, float)
    D11 = np.asarray(plant.D11, float)
    D12 = np.asarray(plant.D12, float)
    # Cell input v = [u delayed (1), u now (1), w (nw)].
    Bv = np.hstack([B2_n, np.zeros((n, 1)), B1_n])
    zero = np.zeros((C1.shape[0], 1))
    Dv = np.hstack([D12, zero, D11] if plant.cost_sees_delay else [zero, D12, D11])
    X = np.zeros((n, N))
    X[:, ix : ix + n] = np.eye(n)
    rows = []
    cache: dict[float, tuple[NDArray[np.float64], ...]] = {}
    for j in range(n_sub):
        tau = float(cuts[j + 1] - cuts[j])
        key = round(tau, 14)
        if key not in cache:
            Phi, Gam = cell_exponential(A_n, Bv, tau)
            cache[key] = (Phi, Gam, _factor_gram(cell_cost_gram(A_n, Bv, C1, Dv, tau)))
        Phi, Gam, L = cache[key]
        V = np.zeros((2 + nw, N))
        if prev[j]:
            V[0, isp + spill.index(int(src_of[j]))] = 1.0
        else:
            V[0, iu + src_of[j]] = 1.0
        V[1, iu + now_of[j]] = 1.0
        c = int(w_of[j])
        V[2:, iW + c * nw : iW + (c + 1) * nw] = np.eye(nw) / np.sqrt(w_len[c])
        rows.append(L @ np.vstack([X, V]))
        X = Phi @ X + Gam @ V
    R = np.vstack(rows)
    if compress:
        R = np.asarray(np.linalg.qr(R, mode="r"))
    nx = n + ns
    A_L = np.zeros((nx, nx))
    A_L[:n] = X[:, :nx]
    B1_L = np.zeros((nx, iu - iW))
    B1_L[:n] = X[:, iW:iu]
    B2_L = np.zeros((nx, r))
    B2_L[:n] = X[:, iu:]
    for i, seg in enumerate(spill):
        B2_L[n + i, seg] = 1.0
    C2_L = np.zeros((1, nx))
    C2_L[0, :n] = np.asarray(plant.C2, float).reshape(n)
    D21_L = np.zeros((1, iu - iW))
    D21_L[0, -1] = plant.sensor_noise
    S = np.zeros((n_sub, r))
    S[np.arange(n_sub), now_of] = 1.0
    return LiftedPlant(
        A_L,
        B1_L,
        B2_L,
        R[:, :nx],
        R[:, iW:iu],
        R[:, iu:],
        C2_L,
        D21_L,
        cuts,
        wb,
        hb,
        S,
        spill,
        n,
        nw,
    )


def lifted_cost(
    lifted: LiftedPlant,
    x0: NDArray[np.float64],
    u_before: NDArray[np.float64],
    W: NDArray[np.float64],
    u: NDArray[np.float64],
) -> float:
    """``sum_k |Z[k]|^2`` of the lifted plant over K periods (``v = 0``).

    Parameters
    ----------
    x0 : ndarray (n,)
        Continuous state at t = 0.
    u_before : ndarray (r,)
        Hold values of the period before t = 0 (only the spilled ones matter).
    W : ndarray (K, n_w * n_wcells)
        Scaled fast-sampled ``w`` per period (``w = W_c / sqrt(tau_c)`` on w cell c, time
        normalised to Ts = 1), ordered cell-major.
    u : ndarray (K, r)
        Hold values per period.

    Returns
    -------
    float
        ``int_0^{K Ts} |z(t)|^2 dt / Ts``.
    """
    xi = np.concatenate([np.asarray(x0, float), np.asarray(u_before, float)[list(lifted.spill)]])
    total = 0.0
    for Wk, uk in zip(W, u, strict=True):
        wk = np.concatenate([Wk, [0.0]])
        Z = lifted.C1 @ xi + lifted.D11 @ wk + lifted.D12 @ uk
        total += float(Z @ Z)
        xi = lifted.A @ xi + lifted.B1 @ wk + lifted.B2 @ uk
    return total
