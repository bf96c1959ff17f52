"""Controller designers; every one of them returns the common :class:`Controller` type.

:mod:`hddbench.controllers.interop` converts controllers from python-control, scipy,
coefficients and ``.mat`` files, and provides the benchmark's notch stage as a ready part.
"""

from ..core.controller import Controller, HoldSchedule
from .interop import Series, Stage, as_controller, as_stage, benchmark_notches, series

__all__ = [
    "Controller",
    "HoldSchedule",
    "Series",
    "Stage",
    "as_controller",
    "as_stage",
    "benchmark_notches",
    "series",
]
