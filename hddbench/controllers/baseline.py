"""The benchmark's own example controller: a discrete PID at Ts and four notches at Ts/2.

BENCHMARK.md "The loop": ``C1(z) = (2 (z^2 - z) + 0.05 z + 70 (z^2 - 2 z + 1)) / (z^2 - z) / 1665``
at Ts, followed (sys_C2) by four second-order notch filters at Ts/2 in series, each
``n+ = A n + B v, out = C n + D v``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..core.controller import Controller

__all__ = [
    "NSS_NOTCHES",
    "NSS_DEMO_PID_NUM",
    "NSS_DEMO_PID_DEN",
    "series_state_space",
    "benchmark_notch_stage",
    "nss_demo_controller",
]

#: (label, A, B, C, D) of the benchmark's notch filters at Ts/2, in series order.
NSS_NOTCHES = (
    ("4100 Hz", [[1.606, -0.8177], [1.0, 0.0]], [0.935, 0.0], [-0.1059, 0.1206], 0.935),
    ("8200 Hz", [[0.8627, -0.4936], [1.0, 0.0]], [0.7434, 0.0], [-0.2204, 0.4382], 0.7434),
    ("12300 Hz", [[0.2247, -0.4117], [1.0, 0.0]], [0.6945, 0.0], [0.01887, 0.5033], 0.6945),
    ("5000 Hz", [[1.533, -0.8506], [1.0, 0.0]], [0.9308, 0.0], [-0.1097, 0.1333], 0.9308),
)

#: The example PID, expanded: (72 z^2 - 141.95 z + 70) / (z^2 - z) / 1665.
NSS_DEMO_PID_NUM = (72.0 / 1665.0, -141.95 / 1665.0, 70.0 / 1665.0)
NSS_DEMO_PID_DEN = (1.0, -1.0, 0.0)

Matrices = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def series_state_space(sections: list[Matrices]) -> Matrices:
    """SISO sections in series (first section first), as one state space."""
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.ones((1, 1))
    for A2, B2, C2, D2 in sections:
        A2 = np.atleast_2d(np.asarray(A2, float))
        n1, n2 = A.shape[0], A2.shape[0]
        B2 = np.asarray(B2, float).reshape(n2, 1)
        C2 = np.asarray(C2, float).reshape(1, n2)
        D2 = np.asarray(D2, float).reshape(1, 1)
        A = np.block([[A, np.zeros((n1, n2))], [B2 @ C, A2]])
        B = np.vstack([B, B2 @ D])
        C = np.hstack([D2 @ C, C2])
        D = D2 @ D
    return A, B, C, D


def benchmark_notch_stage() -> Matrices:
    """The four benchmark notches in series as one state space at Ts/2 (8 states)."""
    sections = [tuple(np.asarray(m, float) for m in (a, b, c, d)) for _, a, b, c, d in NSS_NOTCHES]
    return series_state_space(sections)  # type: ignore[arg-type]


def nss_demo_controller(sample_time: float) -> Controller:
    """The benchmark's example controller: PID at Ts, notch stage at Ts/2."""
    pid = Controller.from_transfer_function(
        NSS_DEMO_PID_NUM, NSS_DEMO_PID_DEN, sample_time, name="nss-demo-pid-notch"
    )
    return pid.followed_by(*benchmark_notch_stage(), rate_multiple=2)
