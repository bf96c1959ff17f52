"""Objective and constraints: ``METRIC[:mean|worst]`` and ``METRIC[:mean|worst](>=|<=)X``.

METRIC is a predicted figure (:data:`hddbench.problems.nss_tf.predict.PREDICTED_METRICS`, %TP) or a
loop
margin of :mod:`hddbench.core.analysis` (``gain_margin_db``, ``phase_margin_deg``, ...).  ``worst``
is over the cases in the metric's own direction (:data:`hddbench.core.metrics.METRICS`): the largest
NRPE, the smallest gain margin.  An objective is minimised if lower is better, else maximised;
its default aggregate is ``mean``, a constraint's ``worst``.  Stability on every case is always
a constraint.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ...core.metrics import METRICS
from ...errors import ConfigError
from ...problems.nss_tf.predict import PREDICTED_METRICS
from ...registry import unknown_name_message

__all__ = [
    "MARGIN_METRICS",
    "TUNABLE_METRICS",
    "Objective",
    "Constraint",
    "parse_objective",
    "parse_constraint",
    "aggregate",
]

#: Loop figures the tuner computes from the lifted loop (hddbench.core.analysis.Margins).
MARGIN_METRICS = (
    "gain_margin_db",
    "phase_margin_deg",
    "max_sensitivity_db",
    "bandwidth_hz",
    "crossover_hz",
    "delay_margin_s",
)
TUNABLE_METRICS = PREDICTED_METRICS + MARGIN_METRICS
AGGREGATES = ("mean", "worst")


def _metric(name: str, where: str) -> str:
    if name not in TUNABLE_METRICS:
        raise ConfigError(unknown_name_message("metric", name, TUNABLE_METRICS), where)
    return name


def _aggregate(text: str | None, default: str, where: str) -> str:
    if text is None:
        return default
    if text not in AGGREGATES:
        raise ConfigError(unknown_name_message("aggregate", text, AGGREGATES), where)
    return text


def aggregate(metric: str, how: str, values: list[float]) -> float:
    """Mean, or worst in the metric's direction, of per-case values (inf allowed)."""
    arr = np.asarray(values, float)
    if how == "mean":
        return float(arr.mean())
    return float(arr.max() if METRICS[metric].better == "lower" else arr.min())


@dataclass(frozen=True)
class Objective:
    """What to optimise: ``metric`` aggregated ``how`` over the cases."""

    metric: str
    how: str = "mean"

    @property
    def sign(self) -> float:
        """+1 to minimise (lower is better), -1 to maximise."""
        return 1.0 if METRICS[self.metric].better == "lower" else -1.0

    @property
    def label(self) -> str:
        return f"{self.metric}:{self.how}"

    @property
    def axis_label(self) -> str:
        """``nrpe_3sigma, mean over cases [%TP]``: the objective named on a plot axis."""
        return axis_label(self.metric, self.how)


@dataclass(frozen=True)
class Constraint:
    """``metric`` aggregated ``how`` must be ``>=`` (or ``<=``) ``bound``."""

    metric: str
    how: str
    op: str
    bound: float

    def margin(self, value: float) -> float:
        """How far inside the constraint ``value`` is (>= 0 satisfied), in the metric's unit."""
        if np.isnan(value):
            return -np.inf
        return value - self.bound if self.op == ">=" else self.bound - value

    @property
    def label(self) -> str:
        return f"{self.metric}:{self.how}{self.op}{self.bound:g}"

    @property
    def axis_label(self) -> str:
        """``gain_margin_db, worst over cases >= 3 [dB]``: the constraint on a plot."""
        return (f"{self.metric}, {self.how} over cases {self.op} {self.bound:g} "
                f"[{METRICS[self.metric].unit}]")


def axis_label(metric: str, how: str) -> str:
    """``nrpe_3sigma, mean over cases [%TP]``: an aggregate with its unit, for plot axes."""
    return f"{metric}, {how} over cases [{METRICS[metric].unit}]"


def parse_objective(text: str) -> Objective:
    """``METRIC[:mean|worst]``."""
    name, _, how = text.strip().partition(":")
    return Objective(_metric(name, "--objective"), _aggregate(how or None, "mean", "--objective"))


_CONSTRAINT = re.compile(
    r"^\s*([a-z_0-9]+)\s*(?::\s*([a-z]+))?\s*(>=|<=)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$"
)


def parse_constraint(text: str) -> Constraint:
    """``METRIC[:mean|worst]>=X`` or ``<=X`` (aggregate default: worst)."""
    m = _CONSTRAINT.match(text)
    if not m:
        raise ConfigError(
            f"'{text}' is not METRIC[:mean|worst]>=X or <=X (e.g. gain_margin_db:worst>=3)",
            "--constraint",
        )
    name, how, op, bound = m.groups()
    return Constraint(
        _metric(name, "--constraint"), _aggregate(how, "worst", "--constraint"), op, float(bound)
    )
