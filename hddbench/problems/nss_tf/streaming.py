"""A run's evaluation streamed over groups of seeds and cases, so memory stays bounded.

For each group of seeds (:func:`hddbench.limits.stream_plan`) the disturbance sequences are
generated, and each group of cases is simulated under them and reduced at once: the figures per
(case, seed) (:func:`hddbench.core.metrics.pes_metrics` on the float64 PES, the intersample position
moments of the engine), the Welch spectra of the loop analysis, and the signals a run folder
keeps (float32).  Nothing of size cases x seeds x samples is held but what is kept.

A case's bits never depend on the group it is simulated in (:mod:`hddbench.core.simulate`) and
:func:`~hddbench.core.metrics.pes_metrics` reduces one row at a time, so the figures equal those of
one batch over every case; seeds are grouped only past
:data:`hddbench.limits.SEED_GROUP_SAMPLES` samples.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...core.loop import ClosedLoop
from ...core.metrics import PERCENT_PER_TRACK, PES_METRICS, pes_metrics
from ...core.simulate import simulate_loops
from ...limits import StreamPlan
from ..nss_common.disturbances import SOURCES, DisturbanceSequences

__all__ = ["Spectra", "Evaluation", "evaluate_stream", "REPORT_REVOLUTIONS"]

#: Revolutions of the report's time plot; the control input over them is always kept.
REPORT_REVOLUTIONS = 3


@dataclass
class Spectra:
    """Welch PSDs of the loop analysis (:func:`hddbench.core.analysis.welch_psd`).

    Attributes
    ----------
    frequency_hz : ndarray (nfp,)
    pes, nrpe : ndarray (C, nfp)
        PSD [(%TP)^2/Hz] of the PES and the NRPE over the evaluation window, mean over seeds
        (NaN for an unstable case).
    sources : ndarray (len(SOURCES), nfp)
        PES PSD of the nominal case under one source alone (NaN when it is unstable).
    """

    frequency_hz: NDArray[np.float64]
    pes: NDArray[np.float64]
    nrpe: NDArray[np.float64]
    sources: NDArray[np.float64]


@dataclass
class Evaluation:
    """What a streamed run keeps.

    Attributes
    ----------
    per_seed : dict of name -> ndarray (C, S)
        PES figures [%TP] (0 for unstable cases, which summarise ignores).
    moments : ndarray (C, S, 3)
        Intersample position count, sum, sum of squares [track] (engine's ``position_moments``).
    stable : ndarray (C,) of bool
    spectral_radius : ndarray (C,)
    pes : ndarray (Ck, Sk, N) of float32
        Kept PES [track] of ``kept_cases`` x ``kept_seeds`` (NaN for unstable cases).
    control : ndarray (Ck, Sk, N, r) of float32 or None
        Kept control input [A], when asked for.
    kept_cases, kept_seeds : list of int
        Indices into the run's cases and seeds.
    control_window : ndarray (n, r) of float32 or None
        Control input [A] of the nominal case, first seed, from ``window_start`` over the
        report's :data:`REPORT_REVOLUTIONS` revolutions (None when it is unstable).
    window_start : int
    spectra : Spectra or None
    """

    per_seed: dict[str, NDArray[np.float64]]
    moments: NDArray[np.float64]
    stable: NDArray[np.bool_]
    spectral_radius: NDArray[np.float64]
    pes: NDArray[np.float32]
    control: NDArray[np.float32] | None
    kept_cases: list[int]
    kept_seeds: list[int]
    control_window: NDArray[np.float32] | None
    window_start: int
    spectra: Spectra | None


def _groups(total: int, size: int) -> list[tuple[int, int]]:
    size = max(1, int(size))
    return [(a, min(total, a + size)) for a in range(0, total, size)]


def evaluate_stream(
    loops: Sequence[ClosedLoop],
    inputs: Callable[[int, int], DisturbanceSequences],
    n_seeds: int,
    *,
    sample_time: float,
    sectors: int,
    start: int,
    plan: StreamPlan,
    keep: str = "first-seed",
    keep_control: bool = False,
    nominal: int = 0,
    spectra: bool = False,
    engine: str = "blocked",
    progress: Callable[[int, int], None] | None = None,
) -> Evaluation:
    """Simulate and reduce every case under every seed, group by group (module docstring).

    Parameters
    ----------
    loops : sequence of ClosedLoop
        One per case.
    inputs : callable
        ``inputs(s0, s1)``: the disturbance sequences of seeds ``s0 .. s1 - 1``.
    n_seeds : int
    sample_time : float
        Ts [s].
    sectors : int
        Samples per revolution.
    start : int
        First evaluated sample.
    plan : StreamPlan
    keep : {"nominal", "first-seed", "all-seeds"}
        Which PES rows to keep (:data:`hddbench.limits.KEEP_SIGNALS`).
    keep_control : bool
        Keep the control input of the same rows.
    nominal : int
        The nominal case (kept with ``keep="nominal"``; per-source spectra; control window).
    spectra : bool
        Compute the Welch spectra of the loop analysis.
    """
    if spectra:  # the analysis module (and scipy.optimize) only when spectra are asked for
        from ...core.analysis import WELCH_NFFT, nrpe, welch_psd
    loops = list(loops)
    C, S = len(loops), int(n_seeds)
    stable = np.array([lp.stable for lp in loops])
    radius = np.array([lp.spectral_radius for lp in loops])
    per_seed = {name: np.zeros((C, S)) for name in PES_METRICS}
    moments = np.zeros((C, S, 3))
    kept_cases = [nominal] if keep == "nominal" else list(range(C))
    kept_seeds = list(range(S)) if keep == "all-seeds" else [0]
    kept_row = {c: i for i, c in enumerate(kept_cases)}
    pes_keep: NDArray[np.float32] | None = None
    ctrl_keep: NDArray[np.float32] | None = None
    window: NDArray[np.float32] | None = None
    psd_sum: NDArray[np.float64] | None = None
    nrpe_sum: NDArray[np.float64] | None = None
    src_sum: NDArray[np.float64] | None = None
    freq: NDArray[np.float64] | None = None
    seed_groups = _groups(S, plan.seed_group)
    case_groups = _groups(C, plan.case_group)
    steps, done = len(seed_groups) * len(case_groups), 0
    N = 0
    for s0, s1 in seed_groups:
        dist = inputs(s0, s1)
        w = dist.loop_inputs()
        N = w.shape[1]
        if pes_keep is None:
            pes_keep = np.full((len(kept_cases), len(kept_seeds), N), np.nan, np.float32)
        ks = [s for s in kept_seeds if s0 <= s < s1]
        nfft = min(WELCH_NFFT, (N - start) // sectors * sectors) if spectra else 0
        for c0, c1 in case_groups:
            group = loops[c0:c1]
            want_ctrl = keep_control and ks and any(c in kept_row for c in range(c0, c1))
            prog = None
            if progress is not None:
                base = done * N

                def prog(d: int, n: int, base: int = base) -> None:
                    progress(base + d, steps * n)

            res = simulate_loops(group, w, sample_time=sample_time, skip=start,
                                 keep_control=bool(want_ctrl), engine=engine, progress=prog)
            moments[c0:c1, s0:s1] = res.position_moments
            for k, c in enumerate(range(c0, c1)):
                if not stable[c]:
                    continue
                figs = pes_metrics(res.pes[k], sectors, start)
                for name in PES_METRICS:
                    per_seed[name][c, s0:s1] = figs[name]
                if c in kept_row and ks:
                    pes_keep[kept_row[c], [kept_seeds.index(s) for s in ks]] = \
                        res.pes[k, [s - s0 for s in ks]]
                    if res.control is not None:
                        if ctrl_keep is None:
                            r = res.control.shape[-1]
                            ctrl_keep = np.full((len(kept_cases), len(kept_seeds), N, r),
                                                np.nan, np.float32)
                        ctrl_keep[kept_row[c], [kept_seeds.index(s) for s in ks]] = \
                            res.control[k, [s - s0 for s in ks]]
                if spectra:
                    x = res.pes[k, :, start:] * PERCENT_PER_TRACK
                    freq, p = welch_psd(x, sample_time, nfft)
                    _, q = welch_psd(nrpe(x, sectors), sample_time, nfft)
                    if psd_sum is None or nrpe_sum is None:
                        psd_sum, nrpe_sum = np.zeros((C, freq.size)), np.zeros((C, freq.size))
                    psd_sum[c] += p.sum(axis=0)
                    nrpe_sum[c] += q.sum(axis=0)
            del res
            done += 1
        if s0 == 0 and stable[nominal]:
            n_win = min(N, start + REPORT_REVOLUTIONS * sectors)
            win = simulate_loops([loops[nominal]], w[:1, :n_win], sample_time=sample_time,
                                 skip=start, keep_control=True, engine=engine)
            assert win.control is not None
            window = win.control[0, 0, start:].astype(np.float32)
        if spectra and stable[nominal]:
            src_sum = _source_spectra(loops[nominal], dist, sample_time, start, nfft, src_sum)
        del w, dist
    assert pes_keep is not None
    spec = None
    if spectra:
        if psd_sum is None or nrpe_sum is None or freq is None:  # no stable case at all
            f = np.asarray(np.fft.rfftfreq(nfft, sample_time), dtype=np.float64)
            psd_sum, nrpe_sum = np.zeros((C, f.size)), np.zeros((C, f.size))
        else:
            f = freq
        psd_sum[~stable] = np.nan
        nrpe_sum[~stable] = np.nan
        src = (src_sum / S if src_sum is not None
               else np.full((len(SOURCES), f.size), np.nan))
        spec = Spectra(f, psd_sum / S, nrpe_sum / S, src)
    return Evaluation(per_seed, moments, stable, radius, pes_keep, ctrl_keep, kept_cases,
                      kept_seeds, window, start, spec)


def _source_spectra(loop: ClosedLoop, dist: DisturbanceSequences, sample_time: float, start: int,
                    nfft: int, acc: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """Add the seed group's per-source PES PSDs of ``loop`` (summed over seeds) to ``acc``.

    By linearity the per-source PES sequences add up to the PES; each source is simulated
    alone, one at a time.
    """
    from ...core.analysis import welch_psd

    out = acc
    for i, source in enumerate(SOURCES):
        w = dist.only(source).loop_inputs()
        res = simulate_loops([loop], w, sample_time=sample_time, skip=start, keep_control=False)
        f, p = welch_psd(res.pes[0, :, start:] * PERCENT_PER_TRACK, sample_time, nfft)
        if out is None:
            out = np.zeros((len(SOURCES), f.size))
        out[i] += p.sum(axis=0)
    assert out is not None
    return out
