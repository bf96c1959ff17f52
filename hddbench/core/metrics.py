"""The benchmark's evaluation (the toolbox's ``evperf`` / ``PES_PlotTD``), exactly.

With the PES in %TP (track x 100) and the samples with ``t = k Ts < 10 ms`` dropped
(N samples left), ``rd = floor(N / sectors)`` revolutions of the first ``rd * sectors`` samples
are stacked as ``X[rev, j]`` (sector j):

- ``RPE[j] = mean_rev X[rev, j]``;  **RPEpp** = max RPE - min RPE;
- **NRPE 3sigma** = ``3 sqrt(mean_j var_j)``, ``var_j`` the sample variance (ddof = 1) of sector j
  across revolutions;
- **PES 3sigma** = ``3 std(PES)`` (ddof = 1) and **TPEpp** = max - min of the PES, both over all N
  evaluated samples;
- **position 3sigma** (ours): ``3 std`` (ddof = 1) of the head position error
  ``y(t) + flutter + RRO`` on the intersample grid over the same window (loop.py), i.e. the true
  off-track motion between samples, without sensor noise.

Every figure is in %TP.  Values are per (case, seed); :func:`summarise` gives per-case means
over seeds, and the mean and worst over cases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MetricInfo",
    "METRICS",
    "PES_METRICS",
    "evaluation_start",
    "pes_metrics",
    "position_3sigma",
    "summarise",
]

PERCENT_PER_TRACK = 100.0
EVALUATION_SKIP_S = 0.010


@dataclass(frozen=True)
class MetricInfo:
    """Unit and direction of a figure (``lower`` or ``higher`` is better).

    ``undefined_is_worst``: an undefined value (None) is worse than every number, as for a
    seek that never settles; otherwise None means "not defined" (a margin without a crossing).
    """

    unit: str
    better: str
    description: str
    undefined_is_worst: bool = False


METRICS: dict[str, MetricInfo] = {
    "nrpe_3sigma": MetricInfo("%TP", "lower", "3 sigma of the non-repeatable position error"),
    "rpe_pp": MetricInfo("%TP", "lower", "peak-to-peak repeatable position error"),
    "pes_3sigma": MetricInfo("%TP", "lower", "3 sigma of the PES"),
    "tpe_pp": MetricInfo("%TP", "lower", "peak-to-peak PES (total position error)"),
    "position_3sigma": MetricInfo("%TP", "lower", "3 sigma of the intersample position error"),
    # loop analysis (hddbench.core.analysis: definitions in its module docstring)
    "gain_margin_db": MetricInfo("dB", "higher", "gain margin at the sampler: smallest |GM| over "
                                 "all phase crossovers (gain change up or down to instability)"),
    "phase_margin_deg": MetricInfo("deg", "higher", "phase margin at the sampler: smallest |PM| "
                                   "over all gain crossovers (lag or lead to instability)"),
    "crossover_hz": MetricInfo("Hz", "higher", "lowest open-loop gain crossover frequency"),
    "bandwidth_hz": MetricInfo("Hz", "higher", "-3 dB bandwidth of S (|S| first reaches -3 dB)"),
    "bandwidth_t_hz": MetricInfo("Hz", "higher", "-3 dB bandwidth of T (|T| first falls to -3 dB)"),
    "max_sensitivity_db": MetricInfo("dB", "lower", "peak sensitivity |S|max at the samples"),
    "delay_margin_s": MetricInfo("s", "higher", "extra loop delay that reaches instability"),
    "max_intersample_sensitivity_db": MetricInfo(
        "dB", "lower", "peak gain from output disturbance to intersample head position error"
    ),
    # short seeking (hddbench.problems.nss_seek.evaluate: the toolbox's evseek)
    "seek_time_ms": MetricInfo("ms", "lower", "time after which the head stays within +-0.1 "
                               "track of the target (None: never settles)",
                               undefined_is_worst=True),
    "overshoot_track": MetricInfo("track", "lower", "largest excursion past the target"),
    "residual_peak": MetricInfo("track", "lower", "peak |FFT| of the residual vibration in the "
                                "resonance band, evseek's window: from the common start max(se) "
                                "over the cases of one seek input and loop gain, 10 ms, "
                                "zero-padded to 2^14"),
    "residual_peak_own_start": MetricInfo("track", "lower", "the residual peak with each case's "
                                          "window from its own seek time"),
    "control_peak_a": MetricInfo("A", "lower", "peak |control input|"),
    "control_rate_peak_a": MetricInfo("A", "lower", "largest change of the held control input "
                                      "between consecutive hold values"),
    # the IEEJ dual-stage benchmark (hddbench.problems.ieej_ds.evaluation)
    "yc_3sigma": MetricInfo("%TW", "lower", "3 sigma of the head position yc on the fast grid"),
    "ycp_max_abs": MetricInfo("nm", "lower", "peak PZT stroke |ycp| over the window"),
    "e_nrpe_3sigma": MetricInfo("%TW", "lower", "NRPE 3 sigma of the sampled error"),
    "e_rpe_pp": MetricInfo("%TW", "lower", "peak-to-peak RPE of the sampled error"),
    "e_3sigma": MetricInfo("%TW", "lower", "3 sigma of the sampled error"),
    "ycp_3sigma": MetricInfo("nm", "lower", "3 sigma of the PZT stroke ycp on the fast grid "
                             "(predicted)"),
}
# each path of a multi-actuator loop alone (hddbench.analysis.loop_transfer(path=...))
for _path in ("vcm", "pzt"):
    METRICS[f"{_path}_gain_margin_db"] = MetricInfo(
        "dB", "higher", f"gain margin of the {_path.upper()} path's open loop alone")
    METRICS[f"{_path}_phase_margin_deg"] = MetricInfo(
        "deg", "higher", f"phase margin of the {_path.upper()} path's open loop alone")
    METRICS[f"{_path}_crossover_hz"] = MetricInfo(
        "Hz", "higher", f"lowest gain crossover of the {_path.upper()} path's open loop alone")
PES_METRICS = ("nrpe_3sigma", "rpe_pp", "pes_3sigma", "tpe_pp")


def evaluation_start(sample_time: float, skip_s: float = EVALUATION_SKIP_S) -> int:
    """First sample index with ``k Ts >= skip_s`` (264 for the benchmark)."""
    return int(math.ceil(skip_s / sample_time - 1e-9))


def pes_metrics(pes_track: NDArray[np.float64], sectors: int, start: int) -> dict[str, NDArray]:
    """NRPE 3sigma, RPEpp, PES 3sigma, TPEpp [%TP] over the last axis (module docstring).

    Parameters
    ----------
    pes_track : ndarray (..., N_total)
        PES [track] from t = 0.
    sectors : int
        Samples per revolution.
    start : int
        First evaluated sample (:func:`evaluation_start`).
    """
    pes_track = np.asarray(pes_track)
    n = pes_track.shape[-1] - start
    rd = n // sectors
    if rd < 2:
        raise ValueError(
            f"the evaluation needs at least 2 revolutions after t = 10 ms; got {n} samples "
            f"({n / sectors:.2f} revolutions)"
        )
    # One (case, seed) row at a time: the temporaries are a few rows, not a few batches, and a
    # row's figures (and bits) never depend on the batch it came in (streamed evaluation).
    lead = pes_track.shape[:-1]
    rows = pes_track.reshape(-1, pes_track.shape[-1])
    out = {name: np.empty(rows.shape[0]) for name in PES_METRICS}
    for i, row in enumerate(rows):
        x = np.asarray(row[start:], float) * PERCENT_PER_TRACK
        revs = x[: rd * sectors].reshape(rd, sectors)
        rpe = revs.mean(axis=0)
        var_j = revs.var(axis=0, ddof=1)
        out["nrpe_3sigma"][i] = 3.0 * np.sqrt(var_j.mean())
        out["rpe_pp"][i] = rpe.max() - rpe.min()
        out["pes_3sigma"][i] = 3.0 * x.std(ddof=1)
        out["tpe_pp"][i] = x.max() - x.min()
    return {name: v.reshape(lead) for name, v in out.items()}


def position_3sigma(moments: NDArray[np.float64]) -> NDArray[np.float64]:
    """3 sigma [%TP] from (count, sum, sum of squares) of the position error [track]."""
    count, s1, s2 = moments[..., 0], moments[..., 1], moments[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s1 / count
        var = (s2 - count * mean * mean) / (count - 1)
    return 3.0 * np.sqrt(np.maximum(var, 0.0)) * PERCENT_PER_TRACK


def summarise(
    per_seed: dict[str, NDArray[np.float64]],
    stable: NDArray[np.bool_],
    case_info: list[dict[str, Any]],
) -> dict[str, Any]:
    """Per-case figures (mean over seeds, and std when S > 1), then mean and worst over cases.

    Parameters
    ----------
    per_seed : dict of name -> ndarray (C, S)
        Figures per case and seed (ignored where ``stable`` is False).
    stable : ndarray (C,)
    case_info : list of dict
        Labels per case (``model``, ``loop_gain``, ``label`` ...), copied into each case entry.

    Returns
    -------
    dict
        ``{"cases": [...], "summary": {"mean": {...}, "worst": {...}, "worst_case": {...},
        "stable_cases": int, "unstable_cases": [labels]}}``; an unstable case has
        ``stable: False`` and ``None`` figures.
    """
    names = list(per_seed)
    cases = []
    n_seeds = next(iter(per_seed.values())).shape[1] if per_seed else 0
    for c, info in enumerate(case_info):
        entry: dict[str, Any] = {**info, "stable": bool(stable[c])}
        for name in names:
            vals = per_seed[name][c]
            entry[name] = float(np.mean(vals)) if stable[c] else None
            if n_seeds > 1:
                entry[f"{name}_std"] = float(np.std(vals, ddof=1)) if stable[c] else None
        cases.append(entry)
    ok = np.flatnonzero(stable)
    mean: dict[str, float | None] = {}
    worst: dict[str, float | None] = {}
    worst_case: dict[str, str | None] = {}
    for name in names:
        if ok.size == 0:
            mean[name] = worst[name] = worst_case[name] = None
            continue
        vals = np.array([cases[i][name] for i in ok])
        better = METRICS[name].better if name in METRICS else "lower"
        j = int(np.argmax(vals) if better == "lower" else np.argmin(vals))
        mean[name] = float(vals.mean())
        worst[name] = float(vals[j])
        worst_case[name] = case_info[int(ok[j])].get("label")
    return {
        "cases": cases,
        "summary": {
            "mean": mean,
            "worst": worst,
            "worst_case": worst_case,
            "stable_cases": int(ok.size),
            "unstable_cases": [case_info[i].get("label") for i in np.flatnonzero(~stable)],
        },
    }
