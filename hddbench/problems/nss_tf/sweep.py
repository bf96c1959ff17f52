"""The NSS benchmark's sweep hooks (:class:`~hddbench.problem.SweepHooks`).

Cases: :func:`hddbench.tasks.sweep.cases.expand_cases` (modal factors, loop gain); loop and
evaluation
exactly as :func:`hddbench.problems.nss_tf.run.run_experiment` (see
:mod:`hddbench.tasks.sweep.compute`); figures
:data:`~hddbench.tasks.sweep.compute.SWEEP_METRICS` [%TP].
"""

from __future__ import annotations

from ...config import RunConfig
from ...core.metrics import evaluation_start
from ...problem import SweepHooks
from ...tasks.sweep.cases import expand_cases
from ...tasks.sweep.compute import SWEEP_METRICS, SweepContext, close_nss, evaluate_nss

__all__ = ["SWEEP_PROBLEM"]


def _context(cfg: RunConfig) -> tuple[SweepContext, list[int]]:
    from .run import design_controller, disturbance_sequences

    ctrl = design_controller(cfg.controller, cfg.plants)
    sim = cfg.simulation
    timing = cfg.plants.timing
    dist = disturbance_sequences(cfg, sim.revolutions * timing.sectors)
    return SweepContext(ctrl, timing, dist.loop_inputs(), evaluation_start(timing.sample_time),
                        sim.intersample_points, sim.engine), list(dist.seeds)


#: The NSS benchmark's hooks.
SWEEP_PROBLEM = SweepHooks(SWEEP_METRICS, expand_cases, _context, close_nss, evaluate_nss)
