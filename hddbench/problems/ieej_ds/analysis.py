"""Loop analysis and spectra of an IEEJ run (what its report reads).

- per case, the loop broken at the sampler (:func:`hddbench.core.analysis.analyse_case`: margins,
  bandwidths, S, T, intersample sensitivity on the fast grid) of the sum of both paths, and the
  open loop of each path alone, ``L = L_vcm + L_pzt``
  (:func:`hddbench.core.analysis.loop_transfer`);
- the spectra of IEEJ_DUAL_STAGE.md section 8: the plain FFT of each window signal (no window
  function, no scaling) as ``20 log10 |FFT|`` [dB] against ``f_j = j / time[-1]``,
  ``time[-1] = (L - 1) Tsc`` (the port's axis), for yc and ycp of every case (first seed) and
  for df and dp; stored as the maximum over log-spaced bands (an envelope, ~3000 points);
- the first revolution of the window of yc and ycp of every case [m].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from ...core.analysis import (
    CaseAnalysis,
    RunAnalysis,
    analyse_case,
    case_records,
    load_analysis_files,
    loop_transfer,
    plot_grid,
    require_analysis_files,
    write_analysis_json,
)
from ...errors import ResultsError
from .evaluation import Window
from .plants import FAST_STEPS, IEEJ_TIMING, cases_data

__all__ = ["IeejAnalysis", "analyse_ieej", "fft_envelope", "IEEJ_ANALYSIS_FILES"]

IEEJ_ANALYSIS_FILES = ("analysis.npz", "analysis.json")
_BANDS = 3000


def fft_envelope(x: NDArray[np.float64], tsc: float, f_lo: float, f_hi: float,
                 bands: int = _BANDS) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Section 8's spectrum of ``x`` (last axis) [dB], max over log-spaced bands in [f_lo, f_hi].

    Returns the band centres [Hz] and ``(..., bands)`` values (NaN for an empty band).
    """
    x = np.asarray(x, float)
    L = x.shape[-1]
    mag = 20.0 * np.log10(np.maximum(np.abs(np.fft.rfft(x, axis=-1)), 1e-300))
    f = np.arange(mag.shape[-1]) / ((L - 1) * tsc)
    edges = np.geomspace(f_lo, f_hi, bands + 1)
    # f ascends, so each band's bins are one contiguous run [lo[b], hi[b]) of the FFT bins
    lo = np.searchsorted(f, edges[:-1], side="left")
    hi = np.searchsorted(f, edges[1:], side="left")
    out = np.full((*mag.shape[:-1], bands), np.nan)
    full = hi > lo
    if full.any():  # the max over each non-empty run, all bands in one reduction
        out[..., full] = np.maximum.reduceat(mag[..., lo[0] : hi[-1]], lo[full] - lo[0],
                                             axis=-1)
    return np.sqrt(edges[:-1] * edges[1:]), out


@dataclass
class IeejAnalysis:
    """Analysis of an IEEJ run (module docstring); ``write``/``read`` are the stored form."""

    cases: list[CaseAnalysis]
    paths: tuple[str, ...]
    path_open_loop: NDArray[np.complex128]  # (C, paths, nf)
    nominal: int
    sample_time: float
    spectrum_hz: NDArray[np.float64]
    spectrum_yc: NDArray[np.float64]  # (C, bands) dB
    spectrum_ycp: NDArray[np.float64]
    spectrum_dist_hz: NDArray[np.float64]
    spectrum_df: NDArray[np.float64]  # (bands,)
    spectrum_dp: NDArray[np.float64]
    trace_yc: NDArray[np.float64]  # (C, 8400) [m]
    trace_ycp: NDArray[np.float64]
    fast_step: float
    window: dict[str, Any]

    @property
    def labels(self) -> list[str]:
        """Case labels."""
        return [c.label for c in self.cases]

    def update_metrics(self, metrics: dict[str, Any]) -> None:
        """The loop figures (hddbench.core.analysis.ANALYSIS_METRICS) per case and summary."""
        RunAnalysis.update_metrics(cast(Any, self), metrics)

    def write(self, folder: Path) -> None:
        """``analysis.npz`` and ``analysis.json``."""
        folder = Path(folder)
        c0 = self.cases[0]
        np.savez(
            folder / "analysis.npz",
            problem="ieej-ds",
            labels=np.array(self.labels),
            sample_time=self.sample_time,
            fast_step=self.fast_step,
            nominal=self.nominal,
            frequency_hz=c0.frequency_hz,
            open_loop=np.stack([c.open_loop for c in self.cases]),
            position=np.stack([c.position for c in self.cases]).astype(np.complex64),
            grid=c0.grid,
            stable=np.array([c.stable for c in self.cases]),
            spectral_radius=np.array([c.spectral_radius for c in self.cases]),
            paths=np.array(self.paths),
            path_open_loop=self.path_open_loop,
            spectrum_hz=self.spectrum_hz,
            spectrum_yc=self.spectrum_yc,
            spectrum_ycp=self.spectrum_ycp,
            spectrum_dist_hz=self.spectrum_dist_hz,
            spectrum_df=self.spectrum_df,
            spectrum_dp=self.spectrum_dp,
            trace_yc=self.trace_yc,
            trace_ycp=self.trace_ycp,
        )
        write_analysis_json(folder, {
            "problem": "ieej-ds",
            "definitions": __doc__,
            "nominal_case": self.nominal,
            "window": self.window,
            "cases": case_records(self.cases),
        })

    @classmethod
    def read(cls, folder: Path) -> IeejAnalysis:
        """Load what :meth:`write` stored.

        Raises
        ------
        ResultsError
            Files missing or not readable.
        """
        folder = Path(folder)
        require_analysis_files(folder, IEEJ_ANALYSIS_FILES)
        try:
            rec, d, cases = load_analysis_files(folder)
            return cls(
                cases, tuple(str(p) for p in d["paths"]), d["path_open_loop"], int(d["nominal"]),
                float(d["sample_time"]), d["spectrum_hz"], d["spectrum_yc"], d["spectrum_ycp"],
                d["spectrum_dist_hz"], d["spectrum_df"], d["spectrum_dp"], d["trace_yc"],
                d["trace_ycp"], float(d["fast_step"]), rec["window"],
            )
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ResultsError(f"{folder}: cannot read the stored analysis ({exc!r})") from None


def analyse_ieej(plants: Any, controller: Any, loops: list[Any], dist: Any, res: Any,
                 win: Window) -> IeejAnalysis:
    """Margins, path open loops, spectra and traces of a run (module docstring).

    ``res`` must hold the positions and the monitored PZT stroke (``keep_position``,
    ``keep_monitor``).
    """
    from .disturbances import fast_step

    timing = plants.timing
    Ts = timing.sample_time
    f_plot = plot_grid(Ts)
    cases = [analyse_case(p, controller, timing, loop=lp, f_plot=f_plot)
             for p, lp in zip(plants, loops, strict=True)]
    paths = tuple(controller.actuators)
    pol = np.stack([
        np.stack([loop_transfer(p, controller, timing, a).siso(f_plot) for a in paths])
        for p in plants
    ])
    tsc = fast_step()
    C = len(cases)

    def window_series(arr: NDArray | None) -> NDArray:
        """(C, samples) of a (C, S, N, g) array, first seed, over the fast-step window."""
        if arr is None:
            return np.full((C, win.samples), np.nan)
        flat = arr[:, 0].reshape(C, -1)
        return flat[:, win.start : win.stop]

    yc = window_series(res.position)
    ycp = window_series(None if res.monitor is None else res.monitor[:, :, :, 0, :])
    fh, s_yc = fft_envelope(yc, tsc, 10.0, 50e3)
    _, s_ycp = fft_envelope(ycp, tsc, 10.0, 50e3)
    fd, s_df = fft_envelope(dist.df[0, win.start : win.stop], tsc, 10.0, 25.2e3)
    _, s_dp = fft_envelope(dist.dp[0, win.start : win.stop], tsc, 10.0, 25.2e3)
    rev = FAST_STEPS * IEEJ_TIMING.sectors
    nominal = next((i for i, p in enumerate(plants) if p.model == 2), 0)  # case 2: RT, gain 1
    return IeejAnalysis(
        cases, paths, pol, nominal, Ts, fh, s_yc, s_ycp, fd, s_df, s_dp,
        np.ascontiguousarray(yc[:, :rev]), np.ascontiguousarray(ycp[:, :rev]), tsc,
        {"rule": win.rule, "fast_start": win.start, "fast_stop": win.stop,
         "figure_values_in_source": cases_data().get("figure_values_in_source", {})},
    )
