"""One straight path: RunConfig -> controller, plants, disturbances -> simulate -> metrics.

Each stage is a plain function that tests call directly; the CLI only parses and prints.
"""

from __future__ import annotations

import csv
import sys
import time
import types
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .cache import cached_generate
from .config import DEFAULT_DESIGN_PLANT, ControllerSpec, RunConfig
from .controllers.base import Controller
from .disturbances import DisturbanceSequences, load_replay
from .errors import ConfigError
from .loop import ClosedLoop, close_loop
from .metrics import METRICS, evaluation_start, pes_metrics, position_3sigma, summarise
from .plants import PlantSet, load_plant_set
from .results import atomic_directory, now_iso, provenance, write_json
from .simulate import SimResult, simulate_loops

__all__ = [
    "RunOutput",
    "design_controller",
    "design_record",
    "disturbance_sequences",
    "case_info",
    "run_experiment",
    "write_run",
    "write_design",
    "METRIC_COLUMNS",
]

METRIC_COLUMNS = ("nrpe_3sigma", "rpe_pp", "pes_3sigma", "tpe_pp", "position_3sigma")


def design_controller(spec: ControllerSpec, plants: PlantSet | None = None) -> Controller:
    """Run the designer of ``spec.kind`` on its design plant set (or ``plants``).

    The designer sees ``spec.design_plant`` when the controller file names one, else the
    experiment's plant set, else ``nss-v1``.
    """
    from .controllers.kinds import controller_kind

    design_plants = (
        load_plant_set(spec.design_plant)
        if spec.design_plant
        else plants
        if plants is not None
        else load_plant_set(DEFAULT_DESIGN_PLANT)
    )
    try:
        ctrl = controller_kind(spec.kind).design(spec.config, design_plants)
    except ConfigError as exc:
        if exc.source is not None:
            raise
        raise ConfigError(exc.detail, spec.source, exc.key) from None  # name the controller file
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


def disturbance_sequences(cfg: RunConfig, n_samples: int) -> DisturbanceSequences:
    """Generate (or replay) the disturbance sequences of a run."""
    sim = cfg.simulation
    if cfg.replay_path is not None:
        return load_replay(cfg.replay_path, n_samples, cfg.plants.timing.torque_per_sample)
    assert cfg.disturbances is not None
    seeds = range(sim.seed, sim.seed + sim.seeds)
    return cached_generate(cfg.disturbances.to_spec(), cfg.plants.timing, n_samples, seeds)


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
    analysis: Any = None  # hddbench.analysis.RunAnalysis (margins, S/T, PSDs) or None


def run_experiment(
    cfg: RunConfig,
    *,
    controller: Controller | None = None,
    progress: Callable[[int, int], None] | None = None,
    keep_control: bool = True,
    analyse: bool = True,
) -> RunOutput:
    """Design (unless given), simulate all cases and seeds in one batch, evaluate.

    With ``analyse`` the loop analysis (hddbench.analysis: margins, S/T, PSDs, per-source PES)
    is added to the metrics and kept for ``analysis.npz`` / ``analysis.json``.

    A plant set of another benchmark problem (``PlantSet.problem``, e.g. the IEEJ dual-stage
    benchmark) runs the same stages with that problem's inputs, window and figures
    (:mod:`hddbench.problems`).
    """
    if cfg.plants.problem != "nss":
        return _run_problem(cfg, controller, progress, keep_control, analyse)
    started = now_iso()
    t0 = time.perf_counter()
    plants = cfg.plants
    ctrl = controller if controller is not None else design_controller(cfg.controller, plants)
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
    dist = disturbance_sequences(cfg, n)
    loops = [close_loop(p, ctrl, timing, sim.intersample_points) for p in plants]
    res = simulate_loops(
        loops,
        dist.loop_inputs(),
        sample_time=timing.sample_time,
        skip=start,
        keep_control=keep_control,
        engine=sim.engine,
        progress=progress,
    )
    per_seed = pes_metrics(np.where(res.stable[:, None, None], res.pes, 0.0), timing.sectors, start)
    per_seed["position_3sigma"] = position_3sigma(res.position_moments)
    metrics = summarise(per_seed, res.stable, case_info(plants))
    for entry, radius in zip(metrics["cases"], res.spectral_radius, strict=True):
        entry["spectral_radius"] = float(radius)
    metrics["units"] = {k: METRICS[k].unit for k in METRIC_COLUMNS}
    metrics["seeds"] = list(dist.seeds)
    analysis = None
    if analyse:
        from .analysis import analyse_run

        analysis = analyse_run(plants, ctrl, loops, dist, res.pes, start)
        analysis.update_metrics(metrics)
    return RunOutput(
        cfg, ctrl, loops, res, metrics, per_seed, started, time.perf_counter() - t0, analysis
    )


def _run_problem(
    cfg: RunConfig,
    controller: Controller | None,
    progress: Callable[[int, int], None] | None,
    keep_control: bool,
    analyse: bool,
) -> RunOutput:
    """:func:`run_experiment` for a plant set of another problem (hddbench.problems)."""
    import importlib

    from .problems import PROBLEMS

    mod = importlib.import_module(PROBLEMS[cfg.plants.problem] + ".run")
    out: RunOutput = mod.run_problem(
        cfg, controller=controller, progress=progress, keep_control=keep_control, analyse=analyse
    )
    return out


def _metrics_csv(path: Path, metrics: dict[str, Any]) -> None:
    from .analysis import ANALYSIS_METRICS

    figures = metrics.get("figures", METRIC_COLUMNS)  # a problem's own figures (hddbench.problems)
    cols = ["index", "label", "model", "loop_gain", "stable", "spectral_radius", *figures]
    cols += [c for c in ANALYSIS_METRICS if metrics["cases"] and c in metrics["cases"][0]]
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


def write_run(
    output: RunOutput,
    out_dir: Path,
    *,
    force: bool = False,
    report: Callable[[Path], None] | None = None,
) -> Path:
    """Write a complete run folder atomically (results.py); ``report(tmp_dir)`` adds figures."""
    cfg = output.config
    res = output.result
    with atomic_directory(out_dir, force) as tmp:
        (tmp / "config.yaml").write_text(yaml.safe_dump(cfg.resolved(), sort_keys=False))
        write_json(tmp / "metrics.json", output.metrics)
        _metrics_csv(tmp / "metrics.csv", output.metrics)
        write_design(tmp, output.controller, cfg.plants, output.loops)
        arrays: dict[str, Any] = {
            "pes": res.pes,
            "labels": np.array(res.labels),
            "sample_time": res.sample_time,
            "seeds": np.array(output.metrics["seeds"], dtype=int),
            "stable": res.stable,
        }
        if res.control is not None:
            arrays["control"] = res.control.astype(np.float32)
            arrays["hold_segments"] = np.array(output.controller.hold.segments)
        np.savez(tmp / "pes.npz", **arrays)
        if output.analysis is not None:
            output.analysis.write(tmp)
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


class _CallableModule(types.ModuleType):
    """This module, callable: ``hddbench.run(experiment, ...)`` is :func:`hddbench.api.run`.

    The package attribute ``hddbench.run`` is this submodule once it is imported, so the public
    function of that name is reached by calling the module.
    """

    def __call__(self, experiment: Any, **kwargs: Any) -> Any:
        from .api import run

        return run(experiment, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
