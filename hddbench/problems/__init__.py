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

__all__ = ["PROBLEMS"]

#: problem name -> module implementing it (imported on demand).
PROBLEMS = {"ieej-ds": "hddbench.problems.ieej_ds"}
