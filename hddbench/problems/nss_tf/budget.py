"""The PES budget of a design and its distance to the minimum-variance limit.

Per case, each disturbance source's share of the predicted PES and NRPE variances
(:mod:`hddbench.predict`, step 4: the sources are independent, so their variances add up to the
total exactly), as 3sigma contributions [%TP] and variance shares; the cumulative PES 3sigma
against frequency (how much of the total lies below each frequency, per source); and the
achieved NRPE 3sigma over the case's limit with the controller's own hold
(:mod:`hddbench.problems.nss_tf.limit`).

A 3sigma contribution ``3 sqrt(var_s)`` does not add linearly: ``sum_s var_s = var`` does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...core.analysis import DiscreteResponse
from ...core.controller import Controller
from ...core.loop import ClosedLoop, close_loop
from ...core.metrics import PERCENT_PER_TRACK
from ...core.plots import plot_cumulative_budget
from ..nss_common.disturbances import SOURCES
from .limit import case_limit
from .predict import (
    NoiseModel,
    Prediction,
    RroModel,
    noise_model,
    predict_experiment,
    rro_model,
)

__all__ = [
    "BUDGET_FIGURES",
    "source_budget",
    "summary_budget",
    "CumulativeSpectrum",
    "cumulative_spectrum",
    "add_limit",
    "predict_with_budget",
    "write_budget_plot",
]

#: The figures a budget splits: predicted key -> variance key of ``entry["budget"]``.
BUDGET_FIGURES = {"pes_3sigma": "pes_variance", "nrpe_3sigma": "nrpe_variance"}
_SCALE = 3.0 * PERCENT_PER_TRACK


def source_budget(entry: dict[str, Any]) -> dict[str, dict[str, float]]:
    """3sigma contribution [%TP] and variance share of every source of one predicted case.

    Parameters
    ----------
    entry : dict
        A case of :func:`hddbench.predict.predict_loops` with ``budget=True``.

    Returns
    -------
    dict
        ``{source: {"pes_3sigma", "pes_share", "nrpe_3sigma", "nrpe_share"}}`` plus
        ``"total"`` (``3 sqrt(sum var)``; for one seed the predicted PES 3sigma itself).
    """
    b = entry["budget"]
    out: dict[str, dict[str, float]] = {s: {} for s in SOURCES}
    out["total"] = {}
    for fig, key in BUDGET_FIGURES.items():
        total = sum(b[s][key] for s in SOURCES)
        for s in SOURCES:
            v = b[s][key]
            out[s][fig] = float(_SCALE * np.sqrt(max(v, 0.0)))
            out[s][fig.replace("3sigma", "share")] = float(v / total) if total > 0 else 0.0
        out["total"][fig] = float(_SCALE * np.sqrt(max(total, 0.0)))
        out["total"][fig.replace("3sigma", "share")] = 1.0
    return out


def summary_budget(entries: Sequence[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """The budget of the mean variance over the stable cases (shares of the mean)."""
    stable = [e for e in entries if e.get("stable") and "budget" in e]
    if not stable:
        return {}
    mean = {
        s: {k: float(np.mean([e["budget"][s][k] for e in stable])) for k in BUDGET_FIGURES.values()}
        for s in SOURCES
    }
    return source_budget({"budget": mean})


@dataclass(frozen=True)
class CumulativeSpectrum:
    """Cumulative PES variance below each frequency, per source (one case).

    Attributes
    ----------
    frequency_hz : ndarray (nf,)
        0 to the Nyquist frequency.
    cumulative : dict of str to ndarray (nf,)
        Per source, the PES variance [track^2] in ``[0, f]`` (the RRO's lines at the
        revolution harmonics as steps, averaged over the phases given).
    """

    frequency_hz: NDArray[np.float64]
    cumulative: dict[str, NDArray[np.float64]]

    def three_sigma(self) -> dict[str, NDArray[np.float64]]:
        """``3 sqrt`` of each cumulative curve and of their sum (``"total"``) [%TP]."""
        out = {s: _SCALE * np.sqrt(np.maximum(c, 0.0)) for s, c in self.cumulative.items()}
        out["total"] = _SCALE * np.sqrt(np.maximum(sum(self.cumulative.values()), 0.0))
        return out


def cumulative_spectrum(
    loop: ClosedLoop, noise: NoiseModel, rro: RroModel, sample_time: float, points: int = 8193
) -> CumulativeSpectrum:
    """The PES spectrum of each source integrated from 0 Hz (trapezoids on a fine grid).

    With the loop's responses from the sensor noise ``H_s``, the output disturbance ``H_r`` and
    the torque samples ``H_t,i`` to the PES, and the flutter filters ``F_m`` (unit white
    drives), the PES spectra of the unit white inputs are ``sigma_s^2 |H_s|^2``,
    ``sigma_t^2 sum_i |H_t,i|^2`` and ``|H_r|^2 sum_m |F_m|^2``; the variance is
    ``2 Ts int_0^{f_N} Phi df``.  The grid (``points`` from 0 to the Nyquist frequency, 1.6 Hz
    apart) resolves the lightest flutter mode (zeta = 0.002 at 3 kHz: 12 Hz wide).  The RRO's
    periodic PES response has its power at the revolution harmonics ``q / (N_s Ts)`` (the mean
    over the phases of ``rro``).
    """
    Ts = sample_time
    f = np.linspace(0.0, 0.5 / Ts, points)
    h = DiscreteResponse(loop.F, loop.G, loop.H[:1], loop.J[:1], Ts)(f)[0]  # (2 + T, nf)
    hf = DiscreteResponse(noise.Af, noise.Bf, noise.Cf, noise.Df, Ts)(f)[0]  # (modes, nf)
    phi = {
        "torque": noise.torque_sigma**2 * np.sum(np.abs(h[2:]) ** 2, axis=0),
        "sensor": noise.sensor_sigma**2 * np.abs(h[0]) ** 2,
        "flutter": np.abs(h[1]) ** 2 * np.sum(np.abs(hf) ** 2, axis=0),
    }
    df = f[1] - f[0]
    cum = {
        s: 2.0 * Ts * np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * df)])
        for s, p in phi.items()
    }
    ns = rro.sequence.size
    fq = np.arange(ns // 2 + 1) / (ns * Ts)
    hr = DiscreteResponse(loop.F, loop.G[:, 1:2], loop.H[:1], loop.J[:1, 1:2], Ts)(fq)[0, 0]
    spec = np.abs(np.fft.rfft(rro.revolution(rro.phases), axis=1) * hr[None, :]) ** 2 / ns**2
    spec[:, 1 : (ns + 1) // 2] *= 2.0  # one-sided: both signs of each harmonic
    spec[:, 0] = 0.0  # the mean is not part of the spread
    steps = np.cumsum(spec.mean(axis=0))
    cum["rro"] = steps[np.searchsorted(fq, f, side="right") - 1]
    return CumulativeSpectrum(f, {s: cum[s] for s in SOURCES})


def add_limit(pred: Prediction, cfg: Any, controller: Controller) -> None:
    """Add the NRPE limit with the controller's hold and the distance to it, per case and in the
    summary (``nrpe_limit_3sigma``, ``limit_ratio`` = achieved / limit)."""
    timing = cfg.plants.timing
    noise = noise_model(cfg.disturbances.to_spec(), timing)
    ratios = []
    for plant, case, entry in zip(cfg.plants, pred.cases, pred.metrics["cases"], strict=True):
        lim = case_limit(plant, controller.hold, timing, noise,
                         cfg.simulation.intersample_points, intersample=False)
        case["nrpe_limit_3sigma"] = entry["nrpe_limit_3sigma"] = lim.nrpe_3sigma
        if case.get("stable"):
            ratio = case["nrpe_3sigma"] / lim.nrpe_3sigma
            case["limit_ratio"] = entry["limit_ratio"] = ratio
            ratios.append(ratio)
    if ratios:
        pred.metrics["summary"]["limit_ratio"] = {"mean": float(np.mean(ratios)),
                                                  "worst": float(np.max(ratios))}


def predict_with_budget(
    cfg: Any, controller: Controller, *, limit: bool = True, phases: str = "seeds"
) -> Prediction:
    """:func:`hddbench.predict.predict_experiment` with the budget per case and in the summary
    (``metrics["cases"][i]["budget"]``, ``metrics["summary"]["budget"]``) and, with ``limit``,
    the distance to the limit (:func:`add_limit`)."""
    pred = predict_experiment(cfg, controller=controller, phases=phases, budget=True)
    for case, entry in zip(pred.cases, pred.metrics["cases"], strict=True):
        if case.get("stable"):
            entry["budget"] = case["budget_3sigma"] = source_budget(case)
    pred.metrics["summary"]["budget"] = summary_budget(pred.cases)
    if limit:
        add_limit(pred, cfg, controller)
    return pred


def write_budget_plot(path: Any, cfg: Any, controller: Controller, pred: Prediction) -> Any:
    """:func:`hddbench.plots.plot_cumulative_budget` of the nominal case (model 1 at loop gain
    1, else case 0), with its NRPE limit when ``pred`` has it."""
    timing = cfg.plants.timing
    spec = cfg.disturbances.to_spec()
    plants = list(cfg.plants)
    nominal = next((i for i, p in enumerate(plants) if p.model == 1 and p.loop_gain == 1.0), 0)
    loop = close_loop(plants[nominal], controller, timing, cfg.simulation.intersample_points)
    seeds = range(cfg.simulation.seed, cfg.simulation.seed + cfg.simulation.seeds)
    cs = cumulative_spectrum(loop, noise_model(spec, timing), rro_model(spec, timing, seeds),
                             timing.sample_time)
    return plot_cumulative_budget(path, cs.frequency_hz, cs.three_sigma(), plants[nominal].label,
                                  pred.cases[nominal].get("nrpe_limit_3sigma"),
                                  0.5 / timing.sample_time)
