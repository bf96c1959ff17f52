"""kind: pid, the benchmark example's PID form by its gains, with the notch stage."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import freqz, ss2tf

from hddbench.controllers.baseline import nss_demo_controller
from hddbench.controllers.pid import NotchSection, PidConfig, design, notch_section


def test_the_benchmark_example_by_its_gains(nss_v1):
    """Kp = 2/1665, Ki = 0.05/1665, Kd = 70/1665 is the benchmark's example controller."""
    ctrl = design(PidConfig(kind="pid", kp=2 / 1665, ki=0.05 / 1665, kd=70 / 1665), nss_v1)
    ref = nss_demo_controller(nss_v1.timing.sample_time)
    assert ctrl.hold.segments == ref.hold.segments == (0.5, 0.5)
    for m in "ABCD":
        np.testing.assert_allclose(getattr(ctrl, m), getattr(ref, m), rtol=0, atol=1e-15)


def test_designed_notch_is_exact_at_its_frequency(nss_v1):
    Ts2 = nss_v1.timing.sample_time / 2
    A, B, C, D = notch_section(NotchSection(f_hz=4100, zeta_zero=0.0, zeta_pole=0.2), Ts2)
    num, den = ss2tf(A, B, C, D)
    _, h = freqz(num[0], den, worN=[4100.0, 50.0], fs=1 / Ts2)
    assert abs(h[0]) < 1e-12
    assert abs(h[1]) == pytest.approx(1.0, abs=1e-4)
    # a depth zeta_zero / zeta_pole at the centre
    A, B, C, D = notch_section(NotchSection(f_hz=4100, zeta_zero=0.02, zeta_pole=0.2), Ts2)
    num, den = ss2tf(A, B, C, D)
    _, h = freqz(num[0], den, worN=[4100.0], fs=1 / Ts2)
    assert abs(h[0]) == pytest.approx(0.1, rel=1e-9)


def test_without_notch_single_rate(nss_v1):
    ctrl = design(PidConfig(kind="pid", kp=1e-3, ki=1e-5, kd=3e-2, notch=False), nss_v1)
    assert ctrl.hold.segments == (1.0,) and ctrl.order == 2
