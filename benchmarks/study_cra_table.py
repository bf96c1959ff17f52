"""Which benchmark setting moves the CRA-PID figures onto the paper's Table (issue 26)?

The CRA-PID paper (Chaoraingern et al., first seed) prints, for the nominal case of the
toolbox's track-following simulation with its Fig. 7 loop (CRA-PID at Ts + the benchmark's Ts/2
notches): k = 1: NRPE 3sigma 9.95, RPEpp 16.33, PES 3sigma 12.92 %TP (its eq. (38) and Fig. 8);
k = 1.25: 8.94, 11.94, 11.02 (eq. (41), Fig. 12).  hddbench simulates 9.22 / 8.05 (NRPE 3sigma),
7-10 % below, and an independent simulation agrees with hddbench, so the offset is a setting of
the paper's runs.  This study changes ONE setting at a time and reports the nominal figures of
both gains; the last rows fit, per random source, the one intensity that would reproduce the
paper's NRPE 3sigma for each gain, and check the best fit by simulation.

Every row is the analytic predictor (:mod:`hddbench.problems.nss_tf.predict`: the exact
expectation of the simulated figures, milliseconds per case) on the ordinary designer's loops,
except the rows
marked ``sim`` (``hddbench.api.run``, 1000 revolutions, seeds as stated).  Columns: NRPE 3sigma,
RPEpp, PES 3sigma [%TP] for k = 1 and k = 1.25, and the NRPE ratio paper / row.

Run: ``python benchmarks/study_cra_table.py`` (``--markdown`` for the docs table,
``--no-sim`` for the predictor rows only; the simulations take about 10 s on one core).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hddbench.api import _experiment_config, run
from hddbench.core.loop import close_loop
from hddbench.problems.nss_tf.predict import (
    Window,
    evaluation_window,
    noise_model,
    predict_loops,
    rro_model,
)
from hddbench.problems.nss_tf.run import design_controller

#: The paper's Table (nominal case): NRPE 3sigma, RPEpp, PES 3sigma [%TP].
PAPER = {1.0: (9.95, 16.33, 12.92), 1.25: (8.94, 11.94, 11.02)}
GAINS = (1.0, 1.25)
_SOURCES = ("torque", "sensor", "flutter")


def experiment(k: float, *, plant: str = "nss-v1", notch: bool = True, revolutions: int = 1000,
               seeds: int = 1, seed: int = 0, **scales: Any) -> dict[str, Any]:
    """The cra-k1 / cra-k1.25 experiment as a mapping, with source scales / switches."""
    dist: dict[str, Any] = {"torque": {}, "sensor": {}, "flutter": {}, "rro": {}}
    for key, value in scales.items():
        src, what = key.split("_", 1)
        dist[src][what] = value
    return {
        "name": f"cra-study-k{k:g}", "plant": plant, "disturbances": dist,
        "controller": {"kind": "cra-pid", "name": f"cra-pid-k{k:g}", "plant": "nss-v1",
                       "tau": 0.0016, "alpha": [1.2, 6.0, 6.0], "k": k,
                       "scaling": "paper-eq39", "notch": notch},
        "simulation": {"revolutions": revolutions, "seeds": seeds, "seed": seed,
                       "intersample_points": 1},
    }


_LOOPS: dict[tuple[float, str, bool], Any] = {}


def predicted(k: float, *, window: Window | None = None, **kw: Any) -> tuple[float, ...]:
    """Predicted nominal (case 0) NRPE 3sigma, RPEpp, PES 3sigma [%TP]; NaN when unstable."""
    cfg = _experiment_config(experiment(k, **kw), None, None, "0", "study")
    key = (k, kw.get("plant", "nss-v1"), kw.get("notch", True))
    if key not in _LOOPS:
        ctrl = design_controller(cfg.controller, cfg.plants)
        _LOOPS[key] = [close_loop(p, ctrl, cfg.plants.timing, 1) for p in cfg.plants]
    spec = cfg.disturbances.to_spec()
    sim = cfg.simulation
    timing = cfg.plants.timing
    win = window or evaluation_window(timing, sim.revolutions)
    c = predict_loops(_LOOPS[key], noise_model(spec, timing),
                      rro_model(spec, timing, range(sim.seed, sim.seed + sim.seeds)), win)[0]
    if not c["stable"]:
        return (np.nan, np.nan, np.nan)
    return (c["nrpe_3sigma"], c["rpe_pp"], c["pes_3sigma"])


def simulated(k: float, **kw: Any) -> tuple[float, ...]:
    """Simulated nominal figures, mean over the seeds [%TP]."""
    r = run(experiment(k, **kw), cases="0", analyse=False)
    s = r.metrics["cases"][0]
    return tuple(float(np.mean(s[m] if isinstance(s[m], list) else [s[m]]))
                 for m in ("nrpe_3sigma", "rpe_pp", "pes_3sigma"))


def source_variances(k: float) -> dict[str, float]:
    """Each random source's share of the nominal NRPE variance, (3 sigma)^2 [%TP^2]."""
    off: dict[str, Any] = {f"{s}_enabled": False for s in (*_SOURCES, "rro")}
    out = {}
    for s in _SOURCES:
        out[s] = predicted(k, **{**off, f"{s}_enabled": True})[0] ** 2
    return out


def rows(with_sim: bool) -> list[tuple[str, str, dict[float, tuple[float, ...]]]]:
    """(setting, how, {k: figures}) rows of the study."""
    out: list[tuple[str, str, dict[float, tuple[float, ...]]]] = []

    def add(name: str, **kw: Any) -> None:
        out.append((name, "predict", {k: predicted(k, **kw) for k in GAINS}))

    out.append(("paper's Table (eqs. (38), (41))", "paper", dict(PAPER)))
    add("benchmark as specified (hddbench default)")
    for s in _SOURCES:
        add(f"{s} noise x sqrt(2) (variance x 2)", **{f"{s}_scale": 2**0.5})
        add(f"{s} noise x 1/sqrt(2)", **{f"{s}_scale": 2**-0.5})
    add("flutter off", flutter_enabled=False)
    add("RRO off", rro_enabled=False)
    add("RRO without the RROSequence", rro_sequence=False)
    add("Ver.2 plant (nss-v2 m01: Kf = 1.0, Ver.2 modes)", plant="nss-v2")
    add("no notch stage (CRA-PID alone)", notch=False)
    add("100 revolutions", revolutions=100)
    add("20 revolutions", revolutions=20)
    timing = _experiment_config(experiment(1.0), None, None, "0", "study").plants.timing
    full = evaluation_window(timing, 1000)
    add("window from t = 0 (no 10 ms drop)", window=replace(full, start=0))
    for seed in (1, 2, 3, 4):
        add(f"seed {seed} (RRO phases; noise expectation unchanged)", seed=seed)
    # the one intensity per source that puts the predicted NRPE on the paper's, per gain
    share = {k: source_variances(k) for k in GAINS}
    base = {k: predicted(k)[0] ** 2 for k in GAINS}
    fits: dict[str, dict[float, float]] = {}
    for s in _SOURCES:
        fits[s] = {k: float(np.sqrt(1 + (PAPER[k][0] ** 2 - base[k]) / share[k][s]))
                   for k in GAINS}
        out.append((f"fit: {s} scale for the paper's NRPE (k=1: {fits[s][1.0]:.3f}, "
                    f"k=1.25: {fits[s][1.25]:.3f})", "fit", {}))
    allr = {k: float(np.sqrt(PAPER[k][0] ** 2 / base[k])) for k in GAINS}
    out.append((f"fit: all random sources scale (k=1: {allr[1.0]:.3f}, k=1.25: "
                f"{allr[1.25]:.3f})", "fit", {}))
    best = float(np.mean(list(fits["sensor"].values())))
    add(f"sensor noise x {best:.3f} (the common sensor fit)", sensor_scale=best)
    phases, figs = phase_search(best)
    err = np.zeros(phases.shape[0])
    for k in GAINS:
        err += np.sum(((figs[k] - np.array(PAPER[k][1:])) / np.array(PAPER[k][1:])) ** 2, -1)
    j = int(np.argmin(err))
    ph = ", ".join(f"{v / np.pi:.3g}π" for v in phases[j])
    out.append((f"sensor x {best:.3f} and the RRO phases ({ph}) closest to the paper's RPEpp and "
                f"PES 3σ of both gains (16^3 grid)", "predict",
                {k: (predicted(k, sensor_scale=best)[0], *figs[k][j]) for k in GAINS}))
    if with_sim:
        out.append(("benchmark as specified, 5 seeds", "sim",
                    {k: simulated(k, seeds=5) for k in GAINS}))
        out.append((f"sensor noise x {best:.3f}, 5 seeds", "sim",
                    {k: simulated(k, seeds=5, sensor_scale=best) for k in GAINS}))
    return out


def phase_search(sensor_scale: float, grid: int = 16) -> tuple[NDArray, dict[float, NDArray]]:
    """RPEpp and PES 3sigma of both gains over a grid of the three RRO phases [rad].

    MATLAB's runs used one phase set (``rand('state', 4)``, which numpy cannot reproduce) for
    both gains; this asks whether one phase set gives the paper's RPEpp and PES 3sigma at once.
    Returns the phase sets (P, 3) and per gain the figures (P, 2).
    """
    g = np.arange(grid) * 2 * np.pi / grid
    phases = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    out = {}
    for k in GAINS:
        cfg = _experiment_config(experiment(k, sensor_scale=sensor_scale), None, None, "0",
                                 "study")
        predicted(k, sensor_scale=sensor_scale)  # the loops
        spec, timing = cfg.disturbances.to_spec(), cfg.plants.timing
        rro = rro_model(spec, timing, [0])
        rro = replace(rro, phases=phases)
        c = predict_loops(_LOOPS[(k, "nss-v1", True)], noise_model(spec, timing), rro,
                          evaluation_window(timing, 1000), samples=32)[0]
        out[k] = np.stack([c["per_seed"]["rpe_pp"], c["per_seed"]["pes_3sigma"]], -1)
    return phases, out


def _cell(v: float) -> str:
    return "unstable" if not np.isfinite(v) else f"{v:.2f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table")
    ap.add_argument("--no-sim", action="store_true", help="predictor rows only")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    table = rows(not args.no_sim)
    head = ["setting", "how", "k=1 NRPE 3σ", "RPEpp", "PES 3σ", "paper/row",
            "k=1.25 NRPE 3σ", "RPEpp", "PES 3σ", "paper/row"]
    lines = []
    for name, how, figs in table:
        cells = [name, how]
        for k in GAINS:
            if k in figs:
                f = figs[k]
                cells += [_cell(x) for x in f]
                cells.append("–" if how == "paper" or not np.isfinite(f[0])
                             else f"{PAPER[k][0] / f[0]:.3f}")
            else:
                cells += ["–"] * 4
        lines.append(cells)
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for c in lines:
            print("| " + " | ".join(c) + " |")
    else:
        for c in [head, *lines]:
            print("  ".join(f"{x:>10}" if i else f"{x:<62}" for i, x in enumerate(c)))
    print(f"\n({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
