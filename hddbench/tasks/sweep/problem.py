"""What a benchmark problem supplies to a sweep: its cases, its loop, its evaluation, its figures.

The sweep's runner, store, executors, tables and plots are problem-free; they call the
:class:`SweepProblem` of the experiment's plant set (``PlantSet.problem``):

- ``nss`` (the NSS benchmark): modal perturbations of :mod:`hddbench.tasks.sweep.cases`, the
  loop and evaluation of :func:`hddbench.problems.nss_tf.run.run_experiment`, the %TP figures of
  :data:`SWEEP_METRICS`;
- ``ieej-ds`` (the IEEJ dual-stage benchmark): :mod:`hddbench.problems.ieej_ds.sweep`.

A problem is looked up by name inside each chunk (:func:`sweep_problem`), so a
:class:`~hddbench.tasks.sweep.compute.SweepContext` carries only the name and stays picklable
for the process and Dask executors.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import import_module
from typing import TYPE_CHECKING, Any

from ...errors import ConfigError

if TYPE_CHECKING:
    from ...config import RunConfig
    from ...core.loop import ClosedLoop
    from ...perturbation import PerturbationSpec
    from ...problems.nss_common.plants import Plant, PlantSet
    from .cases import SweepCase
    from .compute import SweepContext

__all__ = ["SweepProblem", "sweep_problem", "SWEEP_PROBLEMS"]


@dataclass(frozen=True)
class SweepProblem:
    """The hooks of one problem.

    Attributes
    ----------
    name : str
        ``PlantSet.problem``.
    metrics : tuple of str
        Figures per (case, seed), names of :data:`hddbench.core.metrics.METRICS` (which gives
        units).
    expand : callable
        ``expand(spec, plants) -> list[SweepCase]``: the cases of a perturbation spec around the
        experiment's plant set (raises ConfigError for a parameter the problem does not have).
    context : callable
        ``context(cfg) -> (SweepContext, seeds)``: controller, disturbances, window, once.
    close : callable
        ``close(ctx, plant) -> ClosedLoop``: one case's lifted loop.
    evaluate : callable
        ``evaluate(ctx, loops) -> (SimResult, {metric: ndarray (C, S)})``: one batch.
    """

    name: str
    metrics: tuple[str, ...]
    expand: Callable[[PerturbationSpec, PlantSet], list[SweepCase]]
    context: Callable[[RunConfig], tuple[SweepContext, list[int]]]
    close: Callable[[SweepContext, Plant], ClosedLoop]
    evaluate: Callable[[SweepContext, Sequence[ClosedLoop]], tuple[Any, dict[str, Any]]]


#: Problem name -> module holding its ``SWEEP_PROBLEM``.
SWEEP_PROBLEMS = {
    "nss": "hddbench.problems.nss_tf.sweep",
    "ieej-ds": "hddbench.problems.ieej_ds.sweep",
}


def sweep_problem(name: str, source: str | None = None) -> SweepProblem:
    """The hooks of problem ``name``.

    Raises
    ------
    ConfigError
        A problem sweeps do not know.
    """
    if name not in SWEEP_PROBLEMS:
        raise ConfigError(
            f"sweeps run the problems {', '.join(SWEEP_PROBLEMS)}; the experiment's plant set is "
            f"of the '{name}' problem", source, "plant",
        )
    problem: SweepProblem = import_module(SWEEP_PROBLEMS[name]).SWEEP_PROBLEM
    return problem
