"""Benchmark problems beyond the NSS track-following benchmark, each as data plus rules.

A problem supplies its plant sets, its disturbance set, its evaluation window and figures and its
report section; the plant, controller, lifted loop and engine are the shared ones
(:mod:`hddbench.problems.nss_common.plants`, :mod:`hddbench.core.controller`,
:mod:`hddbench.core.loop`,
:mod:`hddbench.core.simulate`).  ``PlantSet.problem`` names the problem a plant set belongs to.

- :mod:`hddbench.problems.ieej_ds`: the IEEJ dual-stage (VCM + PZT) benchmark as its public
  Python port runs it.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["PROBLEMS", "problem_predictor"]

#: problem name -> module implementing it (imported on demand).
PROBLEMS = {"ieej-ds": "hddbench.problems.ieej_ds"}


def problem_predictor(problem: str) -> Any:
    """The predictor of another benchmark problem (its ``predict`` module's ``PREDICTOR``), or
    None when the problem has none (:data:`hddbench.problems.PROBLEMS`)."""
    if problem not in PROBLEMS:
        return None
    try:
        mod = importlib.import_module(PROBLEMS[problem] + ".predict")
    except ModuleNotFoundError:
        return None
    return getattr(mod, "PREDICTOR", None)

