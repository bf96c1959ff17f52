"""Batched exact simulation of the lifted benchmark loop, for many cases and seeds at once.

The loop of every case is one LTI recursion at Ts (:mod:`hddbench.core.loop`)::

    X[k+1] = F X[k] + G w[k],     o[k] = H X[k] + J w[k]

It is exact: hold segments of any length, torque updates at Tu and the input delay Td split the
period in :func:`hddbench.core.lifting.discretise_period` by matrix exponentials.

Two engines run it:

- ``"blocked"`` (default, the fast path): time is cut into blocks of L periods.  With the block
  input ``W_b = [w[bL]; ...; w[bL + L - 1]]`` the block-start states obey the short recursion
  ``X_{b+1} = F^L X_b + R W_b`` (``R = [F^{L-1} G, ..., G]``; run in steps of several blocks),
  and the PES and control of a block are ``Obs X_b + T W_b`` with the observability stack
  ``Obs = [H; H F; ...; H F^{L-1}]`` and the block-Toeplitz impulse response ``T`` (``J`` on the
  diagonal, ``H F^{i-j-1} G`` below).  Per case, ``R W`` and ``T W`` are one GEMM over all
  blocks of a chunk, which BLAS runs near peak; inputs that drive the state identically (sensor
  noise and output disturbance) are summed first.  The intersample positions enter the metrics
  only through their sum and sum of squares, which are quadratic forms in ``(X_b, W_b)``: they
  are reduced exactly without forming the positions (see :func:`_run_blocked`).  Groups of
  cases run in threads with one BLAS thread each, on contiguous operands, so a case's
  arithmetic, and its bits, never depend on the batch it is in.
- ``"periodic"`` (reference): the recursion one period at a time, batched over cases and seeds.

Both stream time in chunks, so memory stays bounded; intersample positions are formed only when
asked for (``keep_position``).  Monitored outputs (a PZT stroke, :mod:`hddbench.core.loop`) are
formed
per chunk and reduced to their peak and moments over the evaluation window (kept when asked,
``keep_monitor``).  The evaluation window may start and end inside a period (``window`` in grid
points), as the IEEJ benchmark's does.  No files, no YAML.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from .loop import ClosedLoop

__all__ = ["SimResult", "simulate_loops", "ENGINES"]

ENGINES = ("blocked", "periodic")


@dataclass
class SimResult:
    """Outputs of one batched simulation, shape ``(case, seed, time, ...)``.

    Attributes
    ----------
    pes : ndarray (C, S, N)
        PES [track] at Ts from t = 0 (NaN for unstable cases, which are not simulated).
    control : ndarray (C, S, N, r) or None
        Controller output on each hold segment [A].
    position : ndarray (C, S, N, g) or None
        Head position error on the intersample grid [track] (loop.py docstring).
    position_moments : ndarray (C, S, 3)
        Count, sum and sum of squares of the intersample position error over the evaluation
        window (periods ``k >= skip``), always kept.
    stable : ndarray (C,) of bool
    spectral_radius : ndarray (C,)
        max |eig(F)| of each lifted loop.
    labels : list of str
    sample_time : float
        Ts [s].
    grid : ndarray (g,)
        Intersample instants, fractions of Ts.
    skip : int
        First period of the evaluation window.
    monitors : tuple of str
        Names of the monitored outputs (none for a single-output loop).
    monitor : ndarray (C, S, N, q, g) or None
        Monitored outputs on the grid (kept only when asked).
    monitor_peak : ndarray (C, S, q) or None
        max |monitored output| over the evaluation window.
    monitor_moments : ndarray (C, S, q, 3) or None
        Count, sum and sum of squares of each monitored output over the window.
    window : tuple of int
        Evaluation window ``[w0, w1)`` in grid points (``k g + i``).
    """

    pes: NDArray[np.float64]
    control: NDArray[np.float64] | None
    position: NDArray[np.float64] | None
    position_moments: NDArray[np.float64]
    stable: NDArray[np.bool_]
    spectral_radius: NDArray[np.float64]
    labels: list[str]
    sample_time: float
    grid: NDArray[np.float64]
    skip: int
    monitors: tuple[str, ...] = ()
    monitor: NDArray[np.float64] | None = None
    monitor_peak: NDArray[np.float64] | None = None
    monitor_moments: NDArray[np.float64] | None = None
    window: tuple[int, int] = (0, 0)


def _stack_padded(loops: Sequence[ClosedLoop]) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """F, G, H, J of each loop zero-padded to the largest order (padding is exact: dead states)."""
    n = max(lp.order for lp in loops)
    C = len(loops)
    nw, no = loops[0].G.shape[1], loops[0].H.shape[0]
    F = np.zeros((C, n, n))
    G = np.zeros((C, n, nw))
    H = np.zeros((C, no, n))
    J = np.zeros((C, no, nw))
    for c, lp in enumerate(loops):
        k = lp.order
        F[c, :k, :k] = lp.F
        G[c, :k] = lp.G
        H[c, :, :k] = lp.H
        J[c] = lp.J
    return F, G, H, J


def _merge_matrix(G: NDArray) -> NDArray:
    """0/1 matrix P (groups x nw) summing input columns that are identical in every case's G."""
    nw = G.shape[2]
    groups: list[list[int]] = []
    for j in range(nw):
        for grp in groups:
            if np.array_equal(G[:, :, grp[0]], G[:, :, j]):
                grp.append(j)
                break
        else:
            groups.append([j])
    P = np.zeros((len(groups), nw))
    for i, grp in enumerate(groups):
        P[i, grp] = 1.0
    return P


def _power(F: NDArray, L: int) -> NDArray:
    """``F^L`` of each stacked matrix by repeated squaring."""
    result = np.broadcast_to(np.eye(F.shape[1]), F.shape).copy()
    base = F.copy()
    while L:
        if L & 1:
            result = result @ base
        base = base @ base
        L >>= 1
    return result


def _block_operators(
    F: NDArray, G: NDArray, H: NDArray, J: NDArray, L: int
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``F^L``, ``R`` (C, n, L nw), ``Obs`` (C, L no, n) and ``T`` (C, L no, L nw) for block L."""
    C, n, _ = F.shape
    nw, no = G.shape[2], H.shape[1]
    FiG = np.empty((L, C, n, nw))  # F^i G
    HFi = np.empty((L, C, no, n))  # H F^i
    FiG[0] = G
    HFi[0] = H
    for i in range(1, L):
        FiG[i] = F @ FiG[i - 1]
        HFi[i] = HFi[i - 1] @ F
    FL = _power(F, L)
    R = np.concatenate([FiG[L - 1 - i] for i in range(L)], axis=2)  # (C, n, L nw)
    Obs = np.concatenate([HFi[i] for i in range(L)], axis=1)  # (C, L no, n)
    T = np.zeros((C, L * no, L * nw))
    markov = [J] + [H @ FiG[d - 1] for d in range(1, L)]  # H F^{d-1} G
    for i in range(L):
        for j in range(i + 1):
            T[:, i * no : (i + 1) * no, j * nw : (j + 1) * nw] = markov[i - j]
    return FL, R, Obs, T


def simulate_loops(
    loops: Sequence[ClosedLoop],
    w: NDArray[np.float64],
    *,
    sample_time: float,
    skip: int = 0,
    keep_control: bool = True,
    keep_position: bool = False,
    engine: str = "blocked",
    block: int = 24,
    chunk: int = 4096,
    progress: Callable[[int, int], None] | None = None,
    workers: int | None = None,
    window: tuple[int, int] | None = None,
    keep_monitor: bool = False,
    simulate_unstable: bool = False,
    super_step: int = 4,
) -> SimResult:
    """Simulate each closed loop under each seed's disturbance sequence.

    Parameters
    ----------
    loops : sequence of ClosedLoop
        One per case; all with the same inputs and outputs (same controller hold and grid).
    w : ndarray (S, N, nw)
        Loop inputs per seed (:meth:`DisturbanceSequences.loop_inputs`), shared by all cases.
    sample_time : float
        Ts [s].
    skip : int
        First period of the evaluation window for the intersample position moments.
    keep_control, keep_position : bool
        Keep the control input / the intersample position arrays.
    engine : {"blocked", "periodic"}
    block : int
        Block length L of the blocked engine [periods].
    chunk : int
        Periods per streamed chunk (rounded to a multiple of ``block``).
    progress : callable, optional
        Called as ``progress(done_periods, total_periods)``.
    workers : int, optional
        Threads, each running a group of cases with one BLAS thread (default: CPU count).
    window : (int, int), optional
        Evaluation window of the position and monitor reductions in grid points ``k g + i``,
        ``[w0, w1)`` (default ``(skip g, N g)``); ``skip`` is then ignored.
    keep_monitor : bool
        Keep the monitored outputs on the grid.
    simulate_unstable : bool
        Simulate every case, whatever its spectral radius (a finite-horizon task such as a seek
        on the marginally stable open loop); ``stable`` still reports Schur stability.
    super_step : int
        Blocks (at least 2) per step of the block-state recursion (:func:`_block_states`;
        its Python loop runs ``blocks / super_step`` times).  Round-off only: a longer step
        suits few seeds and many blocks (the IEEJ benchmark); the NSS runs keep 4.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine '{engine}' (allowed: {', '.join(ENGINES)})")
    loops = list(loops)
    S, N, nw = w.shape
    C = len(loops)
    r = loops[0].hold_segments
    grid = loops[0].grid
    g = grid.size
    sl = loops[0].output_slices
    monitors = loops[0].monitors
    q = len(monitors)
    for lp in loops:
        if lp.G.shape[1] != nw or lp.H.shape[0] != loops[0].H.shape[0]:
            raise ValueError("all loops of one batch need the same inputs and outputs")
    w0, w1 = (skip * g, N * g) if window is None else (int(window[0]), int(window[1]))
    if not 0 <= w0 <= w1 <= N * g:
        raise ValueError(f"evaluation window [{w0}, {w1}) outside the {N * g} grid points")
    win = _Window(w0, w1, g)
    radius = np.array([lp.spectral_radius for lp in loops])
    stable = np.array([lp.stable for lp in loops])
    idx = np.arange(C) if simulate_unstable else np.flatnonzero(stable)
    Cs = idx.size
    # Outputs of the stable cases, contiguous; unstable cases are NaN (never simulated).
    pes_s = np.empty((Cs, S, N))
    control_s = np.empty((Cs, S, N, r)) if keep_control else None
    position_s = np.empty((Cs, S, N, g)) if keep_position else None
    moments_s = np.zeros((Cs, S, 3))
    monitor_s = np.empty((Cs, S, N, q, g)) if keep_monitor and q else None
    mpeak_s = np.zeros((Cs, S, q)) if q else None
    mmom_s = np.zeros((Cs, S, q, 3)) if q else None
    # Every output row is computed whatever is kept, so a case's bits never depend on the flags.
    i_ctrl, i_pos, i_mon = sl["control"], sl["position"], sl["monitor"]
    assert i_ctrl.stop == i_pos.start and i_mon.stop == loops[0].H.shape[0]

    def emit(c0: int, t0: int, out_pc: NDArray, pos: NDArray | None,
             mon: NDArray | None = None) -> None:
        """Store PES and control rows; reduce explicit positions (cases, S, len, g) if given,
        and monitored outputs (cases, S, len, q g) if given."""
        c1, t1 = c0 + out_pc.shape[0], t0 + out_pc.shape[2]
        pes_s[c0:c1, :, t0:t1] = out_pc[..., 0]
        if control_s is not None:
            control_s[c0:c1, :, t0:t1] = out_pc[..., i_ctrl]
        if mon is not None and q:
            mq = mon.reshape(*mon.shape[:3], q, g)
            if monitor_s is not None:
                monitor_s[c0:c1, :, t0:t1] = mq
            peak, mm = win.peak_moments(mq, t0)
            assert mpeak_s is not None and mmom_s is not None
            np.maximum(mpeak_s[c0:c1], peak, out=mpeak_s[c0:c1])
            mmom_s[c0:c1] += mm
        if pos is None:
            return
        if position_s is not None:
            position_s[c0:c1, :, t0:t1] = pos
        m = win.moments(pos, t0)
        if m is not None:
            add_moments(c0, m)

    def add_moments(c0: int, m: NDArray) -> None:
        moments_s[c0 : c0 + m.shape[0]] += m

    if Cs and N:
        F, G, H, J = _stack_padded([loops[i] for i in idx])
        groups = np.array_split(np.arange(Cs), min(workers or os.cpu_count() or 1, Cs))

        def run_group(k: int) -> None:
            cs = groups[k]
            c0, c1 = int(cs[0]), int(cs[-1]) + 1
            prog = progress if k == 0 else None
            part = (F[c0:c1], G[c0:c1], H[c0:c1], J[c0:c1])

            def emit_part(t0: int, out_pc: NDArray, pos: NDArray | None,
                          mon: NDArray | None = None) -> None:
                emit(c0, t0, out_pc, pos, mon)

            def moments_part(m: NDArray) -> None:
                add_moments(c0, m)

            if engine == "periodic":
                _run_periodic(*part, w, chunk, i_pos, emit_part, prog, i_mon)
            else:
                _run_blocked(
                    *part,
                    w,
                    max(1, int(block)),
                    chunk,
                    i_pos,
                    win,
                    keep_position,
                    emit_part,
                    moments_part,
                    prog,
                    i_mon,
                    max(2, int(super_step)),
                )

        # One BLAS thread per worker; workers take disjoint groups of cases, so each case's
        # arithmetic (and its bits) is the same whatever the grouping.
        with threadpool_limits(limits=1, user_api="blas"):
            if len(groups) == 1:
                run_group(0)
            else:
                with ThreadPoolExecutor(len(groups)) as pool:
                    list(pool.map(run_group, range(len(groups))))

    def scatter(part: NDArray | None, shape: tuple[int, ...]) -> NDArray | None:
        if part is None:
            return None
        if Cs == C:
            return part
        full = np.full((C, *shape), np.nan)
        full[idx] = part
        return full

    return SimResult(
        scatter(pes_s, (S, N)),  # type: ignore[arg-type]
        scatter(control_s, (S, N, r)),
        scatter(position_s, (S, N, g)),
        scatter(moments_s, (S, 3)),  # type: ignore[arg-type]
        stable,
        radius,
        [lp.label for lp in loops],
        sample_time,
        grid,
        skip,
        monitors,
        scatter(monitor_s, (S, N, q, g)),
        scatter(mpeak_s, (S, q)),
        scatter(mmom_s, (S, q, 3)),
        (w0, w1),
    )


Emit = Callable[..., None]
Progress = Callable[[int, int], None] | None


@dataclass(frozen=True)
class _Window:
    """The evaluation window ``[w0, w1)`` in grid points ``k g + i`` (``g`` points a period)."""

    w0: int
    w1: int
    g: int

    @property
    def aligned(self) -> bool:
        """True when the window starts and ends on period boundaries."""
        return self.w0 % self.g == 0 and self.w1 % self.g == 0

    def block_inside(self, starts: NDArray, L: int) -> NDArray[np.bool_]:
        """Blocks of L periods starting at ``starts`` that lie wholly in the window."""
        return (starts * self.g >= self.w0) & ((starts + L) * self.g <= self.w1)

    def block_overlaps(self, starts: NDArray, L: int) -> NDArray[np.bool_]:
        """Blocks that hold at least one window point."""
        return (starts * self.g < self.w1) & ((starts + L) * self.g > self.w0)

    def mask(self, t0: int, n: int) -> NDArray[np.bool_]:
        """(n, g) window membership of the points of periods t0 .. t0 + n - 1."""
        idx = (t0 + np.arange(n))[:, None] * self.g + np.arange(self.g)[None, :]
        return (idx >= self.w0) & (idx < self.w1)

    def moments(self, p: NDArray, t0: int) -> NDArray | None:
        """Moments (cases, S, 3) of the window points of ``p`` (cases, S, n, g), periods from
        t0; None when none is inside."""
        n = p.shape[2]
        if self.aligned:  # whole periods (the NSS benchmark: its operation order, its bits)
            a = max(self.w0 // self.g - t0, 0)
            b = min(self.w1 // self.g - t0, n)
            if a >= b:
                return None
            return _moments(p[:, :, a:] if b == n else p[:, :, a:b])
        return self._masked(p, self.mask(t0, n))

    def edge_moments(self, p: NDArray, t0: int, t1: int) -> NDArray | None:
        """As :meth:`moments` for one block from period t0, periods at or after t1 dropped."""
        n = p.shape[2]
        if self.aligned:
            k = t0 + np.arange(n)
            ok = (k >= self.w0 // self.g) & (k < min(t1, self.w1 // self.g))
            return _moments(p[:, :, ok]) if ok.any() else None
        msk = self.mask(t0, n)
        msk[max(t1 - t0, 0) :] = False
        return self._masked(p, msk)

    @staticmethod
    def _masked(p: NDArray, msk: NDArray[np.bool_]) -> NDArray | None:
        return _masked_moments(p, msk) if msk.any() else None

    def peak_moments(self, mq: NDArray, t0: int) -> tuple[NDArray, NDArray]:
        """Peak |.| (cases, S, q) and moments (cases, S, q, 3) of (cases, S, n, q, g) values."""
        msk = self.mask(t0, mq.shape[2])
        Cs, S, _, q, g = mq.shape
        peak = np.zeros((Cs, S, q))
        mom = np.zeros((Cs, S, q, 3))
        if msk.any():
            whole = bool(msk.all())  # a chunk inside the window: no gathered copy
            for j in range(q):
                vals = mq[:, :, :, j, :] if whole else mq[:, :, :, j, :][:, :, msk][..., None]
                # (cases, S, periods, g) or (cases, S, points, 1); max(max, -min) is max |.|
                # exactly, without an array of absolute values
                peak[:, :, j] = np.maximum(vals.max(axis=(2, 3)), -vals.min(axis=(2, 3)))
                mom[:, :, j, 0] = vals.shape[2] * vals.shape[3]
                mom[:, :, j, 1] = vals.sum(axis=(2, 3))
                mom[:, :, j, 2] = np.einsum("cspk,cspk->cs", vals, vals)
        return peak, mom


def _masked_moments(p: NDArray, msk: NDArray[np.bool_]) -> NDArray:
    """Count, sum and sum of squares (cases, S, 3) of ``p[:, :, msk]`` (p: cases, S, n, g)."""
    m = np.empty((p.shape[0], p.shape[1], 3))
    m[:, :, 0] = int(msk.sum())
    for i, pc in enumerate(p):
        v = pc[:, msk]
        m[i, :, 1] = v.sum(axis=1)
        m[i, :, 2] = np.einsum("sk,sk->s", v, v)
    return m


def _moments(p: NDArray) -> NDArray:
    """Count, sum and sum of squares (cases, S, 3) of positions (cases, S, len, g), per case.

    One case at a time, so a case's sums never depend on the size of its group.
    """
    m = np.empty((p.shape[0], p.shape[1], 3))
    m[:, :, 0] = p.shape[2] * p.shape[3]
    for i, pc in enumerate(p):
        m[i, :, 1] = pc.sum(axis=(1, 2))
        m[i, :, 2] = np.einsum("snk,snk->s", pc, pc)
    return m


def _run_periodic(
    F: NDArray,
    G: NDArray,
    H: NDArray,
    J: NDArray,
    w: NDArray,
    chunk: int,
    pos: slice,
    emit: Emit,
    progress: Progress,
    mon: slice | None = None,
) -> None:
    """The reference engine: one period at a time, batched over cases and seeds."""
    S, N, _ = w.shape
    Cs, n, no = F.shape[0], F.shape[1], H.shape[1]
    Ft, Gt, Ht, Jt = (np.swapaxes(M, 1, 2) for M in (F, G, H, J))
    X = np.zeros((Cs, S, n))
    step = max(1, min(chunk, N))
    for t0 in range(0, N, step):
        t1 = min(N, t0 + step)
        out = np.empty((Cs, S, t1 - t0, no))
        for k in range(t0, t1):
            wk = w[:, k][None]  # (1, S, nw)
            out[:, :, k - t0] = X @ Ht + wk @ Jt
            X = X @ Ft + wk @ Gt
        if mon is not None and mon.stop > mon.start:
            emit(t0, out[..., : pos.start], out[..., pos], out[..., mon])
        else:
            emit(t0, out[..., : pos.start], out[..., pos])
        if progress:
            progress(t1, N)



def _block_states(X0: NDArray, drive: NDArray, FLp: list[NDArray]) -> tuple[NDArray, NDArray]:
    """Block-start states ``X_{b+1} = F^L X_b + d_b`` for b < nb, and ``X_nb``.

    Steps of K = ``len(FLp)`` blocks: ``X_{s+K} = F^{LK} X_s + D_K`` with the partial drives
    ``D_i = F^L D_{i-1} + d_{s+i-1}`` formed for all steps at once; the states between follow as
    ``X_{s+i} = F^{Li} X_s + D_i``.  ``FLp[i]`` is ``(F^{Li})'`` per case.  Contiguous operands
    throughout, so each case's bits are its own.
    """
    Cs, S, nb, n = drive.shape
    K = len(FLp)
    ns = -(-nb // K)
    d = np.zeros((Cs, S, ns * K, n))
    d[:, :, :nb] = drive
    d = d.reshape(Cs, S, ns, K, n)
    FLt = FLp[1]
    D = [np.zeros((Cs, S, ns, n))]  # D_0
    for i in range(1, K + 1):
        D.append(np.ascontiguousarray(D[-1] @ FLt[:, None] + d[:, :, :, i - 1]))
    FLK = np.ascontiguousarray(FLp[-1] @ FLt)  # (F^{LK})'
    starts = np.empty((ns + 1, Cs, S, n))
    starts[0] = X0
    DK = np.ascontiguousarray(D[K].transpose(2, 0, 1, 3))
    for j in range(ns):
        np.matmul(starts[j], FLK, out=starts[j + 1])
        starts[j + 1] += DK[j]
    Xs0 = np.ascontiguousarray(starts[:ns].transpose(1, 2, 0, 3))  # (Cs, S, ns, n)
    Xall = np.empty((Cs, S, ns, K, n))
    for i in range(K):
        Xall[:, :, :, i] = Xs0 @ FLp[i][:, None] + D[i]
    Xall = Xall.reshape(Cs, S, ns * K, n)
    if nb < ns * K:
        X_end = Xall[:, :, nb].copy()
    else:
        X_end = starts[ns].copy()
    return np.ascontiguousarray(Xall[:, :, :nb]), X_end


def _run_blocked(
    F: NDArray,
    G: NDArray,
    H: NDArray,
    J: NDArray,
    w: NDArray,
    L: int,
    chunk: int,
    pos: slice,
    win: _Window,
    keep_position: bool,
    emit: Emit,
    add_moments: Callable[[NDArray], None],
    progress: Progress,
    mon: slice | None = None,
    super_step: int = 4,
) -> None:
    """The fast path (module docstring), per case one GEMM per chunk and operator.

    PES and control rows come from ``Obs X_b + T W_b`` (inputs that drive the state
    identically, sensor noise and output disturbance, summed first) plus the feedthrough
    ``J w``.  The intersample positions ``p_b = Op X_b + Tp W_b`` (all inputs) are needed only
    through their sum and sum of squares, so for a block inside the evaluation window they are
    reduced exactly without being formed:

        sum |p_b|^2 = X_b' (Op' Op) X_b + 2 X_b' (Op' Tp) W_b + W_b' (Tp' Tp) W_b,
        sum p_b     = (1' Op) X_b + (1' Tp) W_b;

    blocks across the window's edges, and every block when the positions are kept, are formed
    explicitly.  Each case's arithmetic is its own, so its bits never depend on the batch.
    """
    S, N, nw = w.shape
    Cs, n = F.shape[0], F.shape[1]
    npc = pos.start
    P = _merge_matrix(G)
    nm = P.shape[0]
    Gm = G @ P.T / P.sum(axis=1)
    # PES and control see the merged inputs alike through J too (sensor noise and output
    # disturbance both add to the PES): then J w = J_m w' sits on T's diagonal.
    J_m = J[:, :npc] @ P.T / P.sum(axis=1)
    fold = bool(np.array_equal(J_m @ P, J[:, :npc]))
    J_diag = J_m if fold else np.zeros((Cs, npc, nm))
    FL, R, Obs, T = _block_operators(F, Gm, H[:, :npc], J_diag, L)
    _, _, Op, Tp = _block_operators(F, G, H[:, pos], J[:, pos], L)  # (Cs, L g, n), (.., L nw)
    g = pos.stop - pos.start
    has_mon = mon is not None and mon.stop > mon.start
    mon_merged = False
    if has_mon:
        assert mon is not None
        # monitored outputs see the merged inputs alike through J too (as the PES does): then
        # their block operators act on the merged block input, a smaller product.  A group's
        # J column is its first member's (an average of equal values can differ in the last bit)
        J_mm = J[:, mon][:, :, np.argmax(P, axis=1)]
        mon_merged = bool(np.array_equal(J_mm @ P, J[:, mon]))
        if mon_merged:
            _, _, Om, Tm = _block_operators(F, Gm, H[:, mon], J_mm, L)
        else:
            _, _, Om, Tm = _block_operators(F, G, H[:, mon], J[:, mon], L)
        nq = mon.stop - mon.start

    def per_case(fn: Callable[[int], NDArray]) -> NDArray:
        """``fn(c)`` stacked over cases, each from contiguous 2-D operands (group-independent)."""
        return np.stack([np.ascontiguousarray(fn(c)) for c in range(Cs)])

    def t(M: NDArray) -> NDArray:
        return per_case(lambda c: M[c].T)

    OpT, TpT = t(Op), t(Tp)
    QX = per_case(lambda c: OpT[c] @ Op[c])[:, None]  # Op' Op
    QXW = per_case(lambda c: OpT[c] @ Tp[c])[:, None]  # Op' Tp
    QW = per_case(lambda c: TpT[c] @ Tp[c])[:, None]  # Tp' Tp
    sX = per_case(lambda c: Op[c].sum(axis=0))[:, None, :, None]  # 1' Op
    sW = per_case(lambda c: Tp[c].sum(axis=0))[:, None, :, None]  # 1' Tp
    Opt, Tpt = OpT[:, None], TpT[:, None]
    FLt = t(FL)
    FLp = [np.broadcast_to(np.eye(n), FLt.shape).copy(), FLt]  # ((F^L)^i)' for i < super_step
    for _ in range(2, super_step):
        prev = FLp[-1]
        FLp.append(np.stack([prev[c] @ FLt[c] for c in range(Cs)]))
    if has_mon:
        Omt, Tmt = t(Om)[:, None], t(Tm)[:, None]
    Rt = t(R)[:, None]  # (Cs, 1, L nm, n)
    Obst = t(Obs)[:, None]  # (Cs, 1, n, L npc)
    Tt = t(T)[:, None]  # (Cs, 1, L nm, L npc)
    Jt = None if fold else t(J[:, :npc])[:, None]  # (Cs, 1, nw, npc), when not on T's diagonal
    X = np.zeros((Cs, S, n))
    step = max(L, (chunk // L) * L)
    for t0 in range(0, N, step):
        t1 = min(N, t0 + step)
        nb = -(-(t1 - t0) // L)
        Wf = np.zeros((S, nb * L, nw))
        Wf[:, : t1 - t0] = w[:, t0:t1]  # last, partial block padded with zeros (dropped)
        Wb = Wf.reshape(S, nb, L * nw)
        Wc = (Wf @ P.T).reshape(S, nb, L * nm)
        drive = Wc[None] @ Rt  # (Cs, S, nb, n)
        Xb, X = _block_states(X, drive, FLp)  # (Cs, S, nb, n), state after the chunk
        out = Xb @ Obst  # (Cs, S, nb, L npc)
        out += Wc[None] @ Tt
        out = out.reshape(Cs, S, nb * L, npc)
        if Jt is not None:
            out += Wf[None] @ Jt
        mq = None
        if has_mon:
            Wm = Wc if mon_merged else Wb
            mq = (Xb @ Omt + Wm[None] @ Tmt).reshape(Cs, S, nb * L, nq)[:, :, : t1 - t0]
        if keep_position:
            p = (Xb @ Opt + Wb[None] @ Tpt).reshape(Cs, S, nb * L, g)
            emit(t0, out[:, :, : t1 - t0], p[:, :, : t1 - t0], mq)
        else:
            emit(t0, out[:, :, : t1 - t0], None, mq)
            starts = t0 + L * np.arange(nb)
            inside = np.flatnonzero(win.block_inside(starts, L) & (starts + L <= t1))
            if inside.size:
                Xi = np.ascontiguousarray(Xb[:, :, inside])
                Wi = np.ascontiguousarray(Wb[:, inside])
                # Over the blocks: sum_b X'QX X = <QX, sum_b X X'>, and alike for the cross and
                # W terms; sum_b W W' is shared by every case.  Contiguous operands and
                # reductions over trailing axes keep each case's bits its own.
                XiT = np.ascontiguousarray(np.swapaxes(Xi, 2, 3))  # (Cs, S, n, blocks)
                WiT = np.ascontiguousarray(np.swapaxes(Wi, 1, 2))  # (S, L nw, blocks)
                XX = XiT @ Xi  # (Cs, S, n, n)
                XW = XiT @ Wi[None]  # (Cs, S, n, L nw)
                WW = WiT @ Wi  # (S, L nw, L nw)
                m = np.empty((Cs, S, 3))
                m[:, :, 0] = inside.size * L * g
                m[:, :, 1] = (Xi.sum(axis=2)[..., None, :] @ sX)[..., 0, 0] + (
                    Wi.sum(axis=1)[None, :, None, :] @ sW
                )[..., 0, 0]
                m[:, :, 2] = (
                    (QX * XX).sum(axis=(2, 3))
                    + 2.0 * (QXW * XW).sum(axis=(2, 3))
                    + (QW * WW[None]).sum(axis=(2, 3))
                )
                add_moments(m)
            done = np.zeros(nb, bool)
            done[inside] = True
            edges = np.flatnonzero(win.block_overlaps(starts, L) & ~done)
            for e in (int(i) for i in edges):  # blocks across the window's edges: explicit
                Xe = np.ascontiguousarray(Xb[:, :, e : e + 1])
                We = np.ascontiguousarray(Wb[None, :, e : e + 1])
                p = Xe @ Opt + We @ Tpt
                me = win.edge_moments(p.reshape(Cs, S, L, g), int(starts[e]), t1)
                if me is not None:
                    add_moments(me)
        if progress:
            progress(t1, N)
