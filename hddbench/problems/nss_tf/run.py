"""One straight path: RunConfig -> controller, plants, disturbances -> simulate -> metrics.

Each stage is a plain function that tests call directly; the CLI only parses and prints.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ...config import DEFAULT_DESIGN_PLANT, ControllerSpec, RunConfig
from ...core.controller import Controller
from ...core.loop import ClosedLoop, close_loop
from ...core.memo import cached_close_loop, cached_generate
from ...core.metrics import METRICS, evaluation_start, position_3sigma, summarise
from ...core.simulate import SimResult
from ...errors import ConfigError, DesignError
from ...limits import KEEP_SIGNALS, RunSize, check_memory, estimate_run_memory, resolve_memory_limit
from ...results import atomic_directory, now_iso, provenance, write_json
from ..nss_common.disturbances import DisturbanceSequences, generate, load_replay
from ..nss_common.plants import PlantSet, load_plant_set, nominal_index
from .budget import BUDGET_FILE, budget_record
from .predict import check_predictable
from .streaming import evaluate_stream

__all__ = [
    "RunOutput",
    "design_controller",
    "design_record",
    "disturbance_sequences",
    "case_info",
    "run_experiment",
    "run_size",
    "write_run",
    "pes_arrays",
    "write_design",
    "METRIC_COLUMNS",
]

METRIC_COLUMNS = ("nrpe_3sigma", "rpe_pp", "pes_3sigma", "tpe_pp", "position_3sigma")


def design_controller(
    spec: ControllerSpec, plants: PlantSet | None = None,
    resolve: Callable[[str], PlantSet] | None = None,
) -> Controller:
    """Run the designer of ``spec.kind`` on its design plant set (or ``plants``).

    The designer sees ``spec.design_plant`` when the controller file names one (built by
    ``resolve``, default the NSS plant sets), else the experiment's plant set, else ``nss-v1``.
    """
    from ...controllers.kinds import controller_kind

    design_plants = (
        (resolve or load_plant_set)(spec.design_plant)
        if spec.design_plant
        else plants
        if plants is not None
        else load_plant_set(DEFAULT_DESIGN_PLANT)
    )
    try:
        ctrl = controller_kind(spec.kind).design(spec.config, design_plants)
    except ConfigError as exc:  # a designer's error names no file: name the controller's
        if exc.source is not None:
            raise
        key = ".".join(filter(None, [spec.key, exc.key])) or None
        raise ConfigError(exc.detail, spec.source, key) from None
    except DesignError as exc:
        if str(exc).startswith(spec.source):
            raise
        raise DesignError(f"{spec.source}: {exc}") from None
    except (np.linalg.LinAlgError, FloatingPointError, OverflowError) as exc:
        # the designer's numerics broke down on these parameters (e.g. an overflow to inf)
        raise DesignError(
            f"{spec.source}: the {spec.kind} design failed numerically ({exc}); check the "
            "magnitudes of its parameters"
        ) from None
    if plants is not None and not np.isclose(
        ctrl.sample_time, plants.timing.sample_time, rtol=1e-9, atol=0
    ):
        raise ConfigError(
            f"controller is designed at Ts = {ctrl.sample_time:.6g} s (plant set "
            f"'{design_plants.name}') but the experiment's plant set '{plants.name}' samples at "
            f"Ts = {plants.timing.sample_time:.6g} s",
            spec.source,
            "plant",
        )
    return ctrl


def design_record(
    ctrl: Controller, plants: PlantSet, loops: list[ClosedLoop] | None = None
) -> dict[str, Any]:
    """``design.json``: controller matrices, hold schedule, designer record, per-case stability.

    ``loops`` are the closed loops of ``plants`` with ``ctrl`` when the caller has them already
    (a run); otherwise they are built here.
    """
    if loops is None:
        loops = [close_loop(p, ctrl, plants.timing, 1) for p in plants]
    stability = [
        {"label": p.label, "stable": lp.stable, "spectral_radius": lp.spectral_radius}
        for p, lp in zip(plants, loops, strict=True)
    ]
    rec = {**ctrl.to_dict(), **ctrl.info}
    rec["stability"] = {"plant_set": plants.name, "cases": stability}
    return rec


def case_info(plants: PlantSet) -> list[dict[str, Any]]:
    """Labels of each case for tables and JSON."""
    return [
        {"index": i, "label": p.label, "model": p.model, "loop_gain": p.loop_gain}
        for i, p in enumerate(plants)
    ]


def disturbance_sequences(
    cfg: RunConfig, n_samples: int, seeds: tuple[int, int] | None = None
) -> DisturbanceSequences:
    """Generate (or replay) the disturbance sequences of a run.

    ``seeds = (s0, s1)`` gives only the run's seeds ``s0 .. s1 - 1`` (0-based: the same
    sequences as those rows of the whole set; a streamed run generates one group at a time).
    """
    sim = cfg.simulation
    if cfg.replay_path is not None:
        rec = load_replay(cfg.replay_path, n_samples, cfg.plants.timing.torque_per_sample)
        if seeds is None:
            return rec
        a, b = seeds
        return DisturbanceSequences(rec.torque[a:b], rec.sensor[a:b], rec.flutter[a:b],
                                    rec.rro[a:b], rec.seeds[a:b])
    assert cfg.disturbances is not None
    a, b = seeds if seeds is not None else (0, sim.seeds)
    spec = cfg.disturbances.to_spec()
    if (a, b) == (0, sim.seeds):  # the whole set: memoised (evaluate in optimisation loops)
        return cached_generate(spec, cfg.plants.timing, n_samples,
                               range(sim.seed, sim.seed + sim.seeds))
    # one group of a streamed run: not cached, so only one group is held at a time
    return generate(spec, cfg.plants.timing, n_samples, range(sim.seed + a, sim.seed + b))


def _replay_seeds(cfg: RunConfig) -> int | None:
    """Rows (seeds) of a replay file, read from its header; None for generated disturbances."""
    if cfg.replay_path is None:
        return None
    return disturbance_sequences(cfg, cfg.simulation.revolutions * cfg.plants.timing.sectors
                                 ).n_seeds


@dataclass
class RunOutput:
    """Everything a run produced, before it is written."""

    config: RunConfig
    controller: Controller
    loops: list[ClosedLoop]
    result: SimResult
    metrics: dict[str, Any]
    per_seed: dict[str, np.ndarray]
    started: str
    elapsed_s: float
    analysis: Any = None  # hddbench.core.analysis.RunAnalysis (margins, S/T, PSDs) or None
    #: The streamed evaluation (hddbench.problems.nss_tf.streaming.Evaluation): which signals
    # ``result`` keeps.
    evaluation: Any = None


def run_size(cfg: RunConfig, *, keep: str = "first-seed", keep_control: bool = False,
             analyse: bool = True, loops: list[ClosedLoop] | None = None,
             controller: Controller | None = None, seeds: int | None = None) -> RunSize:
    """What the run's memory depends on (:class:`hddbench.limits.RunSize`)."""
    sim = cfg.simulation
    timing = cfg.plants.timing
    return RunSize(
        cases=len(cfg.plants),
        seeds=seeds if seeds is not None else sim.seeds,
        samples=sim.revolutions * timing.sectors,
        revolutions=sim.revolutions,
        loop_order=max((lp.order for lp in loops), default=0) if loops else 0,
        hold_segments=controller.hold.count if controller is not None else 1,
        intersample_points=sim.intersample_points,
        torque_per_sample=timing.torque_per_sample,
        keep=keep,
        keep_control=keep_control,
        analysis=analyse,
    )


def run_experiment(
    cfg: RunConfig,
    *,
    controller: Controller | None = None,
    progress: Callable[[int, int], None] | None = None,
    keep_control: bool = False,
    analyse: bool = True,
    keep: str = "first-seed",
    max_memory: int | str | None = None,
) -> RunOutput:
    """Design (unless given), simulate all cases and seeds streamed in groups, evaluate.

    With ``analyse`` the loop analysis (hddbench.core.analysis: margins, S/T, PSDs, per-source PES)
    is added to the metrics and kept for ``analysis.npz`` / ``analysis.json``.  ``keep``
    (:data:`hddbench.limits.KEEP_SIGNALS`) and ``keep_control`` choose the float32 signals of
    ``result``; the figures are always computed from the float64 PES.  The run's peak memory is
    estimated before any work and refused past ``max_memory`` (bytes or ``"8GiB"``; default
    half the machine's RAM) with :class:`hddbench.limits.MemoryLimitError`.

    Experiments of another problem run through that problem's ``run``
    (:func:`hddbench.problems.get`).
    """
    if keep not in KEEP_SIGNALS:
        raise ConfigError(f"unknown signals '{keep}' (allowed: {', '.join(KEEP_SIGNALS)})",
                          "--signals")
    started = now_iso()
    t0 = time.perf_counter()
    plants = cfg.plants
    sim = cfg.simulation
    timing = plants.timing
    n = sim.revolutions * timing.sectors
    start = evaluation_start(timing.sample_time)
    if n - start < 2 * timing.sectors:
        need = -(-(start + 2 * timing.sectors) // timing.sectors)
        raise ConfigError(
            f"{sim.revolutions} revolution(s) leave fewer than 2 after the first 10 ms that the "
            f"evaluation drops; use at least {need}",
            cfg.source,
            "simulation.revolutions",
        )
    limit = resolve_memory_limit(max_memory)
    n_seeds = _replay_seeds(cfg)
    sizing = {"keep": keep, "keep_control": keep_control, "analyse": analyse, "seeds": n_seeds}
    check_memory(estimate_run_memory(run_size(cfg, **sizing)), limit)  # type: ignore[arg-type]
    ctrl = controller if controller is not None else design_controller(cfg.controller, plants)
    loops = [cached_close_loop(p, ctrl, timing, sim.intersample_points) for p in plants]
    size = run_size(cfg, loops=loops, controller=ctrl, **sizing)  # type: ignore[arg-type]
    estimate = estimate_run_memory(size)
    check_memory(estimate, limit)
    assert estimate.plan is not None
    nominal = nominal_index(plants)
    ev = evaluate_stream(
        loops,
        lambda s0, s1: disturbance_sequences(cfg, n, (s0, s1)),
        size.seeds,
        sample_time=timing.sample_time,
        sectors=timing.sectors,
        start=start,
        plan=estimate.plan,
        keep=keep,
        keep_control=keep_control,
        nominal=nominal,
        spectra=analyse,
        engine=sim.engine,
        progress=progress,
    )
    res = SimResult(ev.pes, ev.control, None, ev.moments, ev.stable, ev.spectral_radius,  # type: ignore[arg-type]
                    [lp.label for lp in loops], timing.sample_time, loops[0].grid, start)
    per_seed = dict(ev.per_seed)
    per_seed["position_3sigma"] = position_3sigma(ev.moments)
    metrics = summarise(per_seed, res.stable, case_info(plants))
    for entry, radius in zip(metrics["cases"], res.spectral_radius, strict=True):
        entry["spectral_radius"] = float(radius)
    metrics["units"] = {k: METRICS[k].unit for k in METRIC_COLUMNS}
    metrics["seeds"] = (list(range(sim.seed, sim.seed + sim.seeds)) if cfg.replay_path is None
                        else [])
    analysis = None
    if analyse:
        from ...core.analysis import analyse_run

        analysis = analyse_run(plants, ctrl, loops, None, None, start, spectra=ev.spectra)
        analysis.update_metrics(metrics)
    return RunOutput(
        cfg, ctrl, loops, res, metrics, per_seed, started, time.perf_counter() - t0, analysis, ev
    )


def _metrics_csv(path: Path, metrics: dict[str, Any]) -> None:
    figures = metrics.get("figures", METRIC_COLUMNS)  # a problem's own figures (hddbench.problems)
    cols = ["index", "label", "model", "loop_gain", "stable", "spectral_radius", *figures]
    if metrics["cases"] and "gain_margin_db" in metrics["cases"][0]:  # the loop analysis ran
        from ...core.analysis import ANALYSIS_METRICS

        cols += [c for c in ANALYSIS_METRICS if c in metrics["cases"][0]]
    with path.open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(cols)
        for case in metrics["cases"]:
            wr.writerow(["" if case.get(c) is None else case.get(c) for c in cols])


def write_design(
    out: Path, ctrl: Controller, plants: PlantSet, loops: list[ClosedLoop] | None = None
) -> dict[str, Any]:
    """``design.json`` and ``controller.mat`` into ``out`` (``loops``: see design_record)."""
    from scipy.io import savemat

    rec = design_record(ctrl, plants, loops)
    write_json(out / "design.json", rec)
    savemat(out / "controller.mat", ctrl.to_mat_dict())
    return rec


def pes_arrays(output: RunOutput) -> dict[str, Any]:
    """The arrays of ``pes.npz``: the kept signals, compact (float32), and what indexes them.

    ``pes`` [track] (cases kept, seeds kept, N) from t = 0 with ``case_index`` (rows of
    ``labels``) and ``seed_index`` (rows of ``seeds``); ``control`` [A] (..., N, r) only when
    asked for; ``control_window`` [A] (n, r): the nominal case's first seed from sample
    ``control_window_start`` over the report's revolutions (what the report draws).  The
    figures are computed from the float64 PES before it is rounded to float32.
    """
    res = output.result
    ev = output.evaluation
    C, S = len(res.labels), res.pes.shape[1]
    cases = ev.kept_cases if ev is not None else list(range(C))
    seeds = ev.kept_seeds if ev is not None else list(range(S))
    arrays: dict[str, Any] = {
        "pes": np.asarray(res.pes, np.float32),
        "case_index": np.array(cases, dtype=int),
        "seed_index": np.array(seeds, dtype=int),
        "labels": np.array(res.labels),
        "sample_time": res.sample_time,
        "seeds": np.array(output.metrics["seeds"], dtype=int),
        "stable": res.stable,
        "hold_segments": np.array(output.controller.hold.segments),
    }
    if res.control is not None:
        arrays["control"] = np.asarray(res.control, np.float32)
    if ev is not None and ev.control_window is not None:
        arrays["control_window"] = ev.control_window
        arrays["control_window_start"] = ev.window_start
    return arrays


def write_run(
    output: RunOutput,
    out_dir: Path,
    *,
    force: bool = False,
    report: Callable[[Path], None] | None = None,
) -> Path:
    """Write a complete run folder atomically (results.py); ``report(tmp_dir)`` adds figures."""
    cfg = output.config
    with atomic_directory(out_dir, force) as tmp:
        (tmp / "config.yaml").write_text(yaml.safe_dump(cfg.resolved(), sort_keys=False))
        write_json(tmp / "metrics.json", output.metrics)
        _metrics_csv(tmp / "metrics.csv", output.metrics)
        write_design(tmp, output.controller, cfg.plants, output.loops)
        np.savez(tmp / "pes.npz", **pes_arrays(output))
        if output.analysis is not None:
            output.analysis.write(tmp)
            _write_budget(tmp, output)
        if report is not None:
            report(tmp)
        write_json(
            tmp / "run.json",
            provenance(
                cfg.hash,
                cfg.resolved(),
                output.started,
                kind="simulate",
                seeds=output.metrics["seeds"],
                elapsed_s=output.elapsed_s,
                experiment=cfg.name,
                source=cfg.source,
            ),
        )
    return out_dir


def _write_budget(folder: Path, output: RunOutput) -> None:
    """``budget.json``: the predicted PES budget and the distance to the limit (for the report),
    when the predictor has a model of the experiment (generated NSS disturbances)."""
    cfg = output.config
    if getattr(cfg, "problem", "nss-tf") != "nss-tf":  # the budget's sources are NSS-TF's own
        return
    try:
        check_predictable(cfg, "the budget")
    except ConfigError:
        return
    write_json(folder / BUDGET_FILE, budget_record(cfg, output.controller))

