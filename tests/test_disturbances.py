"""Disturbances: amplitudes and rates of BENCHMARK.md, seeded independent streams, replay."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov
from scipy.signal import cont2discrete, lfilter

from hddbench.core import lfilter_kernel
from hddbench.errors import SimulationError
from hddbench.problems.nss_common import flutter_coefficients
from hddbench.problems.nss_common.disturbances import (
    NSS_FLUTTER_MODES,
    DisturbanceSpec,
    FlutterMode,
    SourceSettings,
    flutter_filter,
    generate,
    load_replay,
    rro_sequence,
)
from hddbench.problems.nss_common.plants import NSS_TIMING

N = 220 * 200


@pytest.fixture(scope="module")
def seqs():
    return generate(DisturbanceSpec(), NSS_TIMING, N, [0, 1])


def test_shapes_and_rates(seqs):
    assert seqs.torque.shape == (2, N, 2)  # two values per Ts: Tu = Ts/2
    assert seqs.sensor.shape == seqs.flutter.shape == seqs.rro.shape == (2, N)
    assert seqs.loop_inputs().shape == (2, N, 4)


def test_white_noise_amplitudes(seqs):
    # torque: 1e-4 * sqrt(2 Ts) / sqrt(2 Tu) = 1e-4 * sqrt(2) per Tu sample
    assert seqs.torque.std() == pytest.approx(1e-4 * np.sqrt(2), rel=0.01)
    assert seqs.sensor.std() == pytest.approx(1.5e-2, rel=0.01)


def test_flutter_variance_matches_lyapunov_prediction(seqs):
    """Each mode is the exact ZOH discretisation driven by unit white noise: var = C P C^T."""
    Ts = NSS_TIMING.sample_time
    var = 0.0
    for m in NSS_FLUTTER_MODES:
        w = 2 * np.pi * m.f_hz
        A = np.array([[0, 1], [-w * w, -2 * m.zeta * w]])
        B = np.array([[0], [m.amplitude * 2 * m.zeta * w * w]])
        Ad, Bd, *_ = cont2discrete((A, B, np.array([[1, 0]]), np.zeros((1, 1))), Ts)
        P = solve_discrete_lyapunov(Ad, Bd @ Bd.T, method="bilinear")
        var += P[0, 0]
    assert seqs.flutter[:, 2000:].var() == pytest.approx(var, rel=0.05)


def test_rro_is_harmonics_plus_tiled_sequence(seqs):
    seq = rro_sequence()
    assert seq.size == 220
    resid = seqs.rro[0] - np.tile(seq, N // 220)
    spec = np.abs(np.fft.rfft(resid)) / (N / 2)
    revs = N // 220
    np.testing.assert_allclose(spec[[revs, 2 * revs, 3 * revs]], [0.15, 0.03, 0.006], rtol=1e-9)
    # phases differ between seeds
    assert not np.allclose(seqs.rro[0], seqs.rro[1])


def test_reproducible_and_independent_streams(seqs):
    again = generate(DisturbanceSpec(), NSS_TIMING, N, [0, 1])
    np.testing.assert_array_equal(again.torque, seqs.torque)
    np.testing.assert_array_equal(again.flutter, seqs.flutter)
    no_torque = generate(DisturbanceSpec(torque=SourceSettings(enabled=False)), NSS_TIMING, N, [1])
    np.testing.assert_array_equal(no_torque.sensor[0], seqs.sensor[1])
    assert not no_torque.torque.any()
    half = generate(DisturbanceSpec(sensor=SourceSettings(scale=0.5)), NSS_TIMING, N, [0])
    np.testing.assert_allclose(half.sensor[0], 0.5 * seqs.sensor[0])
    assert np.corrcoef(seqs.sensor[0], seqs.torque[0, :, 0])[0, 1] == pytest.approx(0, abs=0.02)


def test_replay_roundtrip_and_length_check(seqs, tmp_path):
    path = tmp_path / "rec.npz"
    np.savez(
        path,
        torque=seqs.torque[0].ravel(),
        sensor=seqs.sensor[0],
        flutter=seqs.flutter[0],
        rro=seqs.rro[0],
    )
    back = load_replay(path, N, 2)
    np.testing.assert_array_equal(back.loop_inputs()[0], seqs.loop_inputs()[0])
    with pytest.raises(SimulationError, match="array 'torque' has .* needs"):
        load_replay(path, N + 220, 2)


# --------------------------------------------------------------------------- flutter bits
# The flutter sequences are scipy.signal's own (cont2discrete, lfilter) without importing it on
# a run: tabulated coefficients (hddbench/problems/nss_common/flutter_coefficients.py) and
# lfilter's compiled kernel (hddbench/core/lfilter_kernel.py).  The kernel must give lfilter's
# bits exactly.  cont2discrete's own bits are not a constant of scipy: its matrix exponential runs
# through BLAS, whose kernel OpenBLAS picks per processor (Haswell, SkylakeX, ...), and the
# numerator of a lightly damped mode is a difference of nearly equal numbers, so two machines
# differ there by up to ~1e-11 relative.  The table is what fixes the bits on every machine; on
# any one it must agree with that machine's cont2discrete to 1e-10 relative.


def test_flutter_table_holds_cont2discrete_bits_of_every_standard_mode():
    table = flutter_coefficients.tabulated()
    entries = flutter_coefficients.standard_entries()
    assert len(table) == len(entries) == 18  # 9 modes x (NSS, Ohno-Hara) sample times
    for f_hz, zeta, amp, ts in entries:
        w = 2.0 * np.pi * f_hz
        numd, dend, _ = cont2discrete(
            ([amp * 2.0 * zeta * w * w], [1.0, 2.0 * zeta * w, w * w]), ts, method="zoh"
        )
        b, a = flutter_coefficients.zoh_filter(f_hz, zeta, amp, ts)
        np.testing.assert_allclose(b, np.ravel(numd), rtol=1e-10, atol=0, err_msg=f"{f_hz} {ts}")
        np.testing.assert_allclose(a, np.ravel(dend), rtol=1e-10, atol=0, err_msg=f"{f_hz} {ts}")
        assert b[0] == 0.0 and a[0] == 1.0  # strictly proper ZOH numerator, monic denominator


def test_a_mode_outside_the_table_is_computed():
    mode = FlutterMode(f_hz=1234.5, zeta=0.02, amplitude=0.1)
    assert flutter_coefficients.tabulated().get(
        flutter_coefficients._key(1234.5, 0.02, 0.1, NSS_TIMING.sample_time)
    ) is None
    b, a = flutter_filter(mode, NSS_TIMING.sample_time)
    cb, ca = flutter_coefficients.compute(1234.5, 0.02, 0.1, NSS_TIMING.sample_time)
    assert b.tobytes() == cb.tobytes() and a.tobytes() == ca.tobytes()


def _random_filters(rng):
    """Stable (b, a) of orders 1-6 with a0 = 1 and a0 != 1, and the nine flutter filters."""
    filters = [flutter_filter(m, NSS_TIMING.sample_time) for m in NSS_FLUTTER_MODES]
    for order in range(1, 7):
        poles = 0.95 * rng.uniform(-1, 1, order)
        a = np.poly(poles) * rng.choice([1.0, 2.5])
        filters.append((rng.standard_normal(order + 1), a))
    return filters


def test_lfilter_kernel_gives_scipy_lfilter_bits():
    assert lfilter_kernel.compiled_kernel() is not None  # the fast route is really taken here
    rng = np.random.default_rng(7)
    x = rng.standard_normal(50_000)
    for b, a in _random_filters(rng):
        assert lfilter_kernel.lfilter(b, a, x).tobytes() == lfilter(b, a, x).tobytes()


def test_lfilter_without_the_kernel_is_scipy_lfilter(monkeypatch):
    monkeypatch.setattr(lfilter_kernel, "compiled_kernel", lambda: None)
    rng = np.random.default_rng(8)
    x = rng.standard_normal(1000)
    for b, a in _random_filters(rng):
        assert lfilter_kernel.lfilter(b, a, x).tobytes() == lfilter(b, a, x).tobytes()
    # a changed private signature falls back too
    monkeypatch.setattr(lfilter_kernel, "compiled_kernel", lambda: (lambda *args: 1 / 0.0))
    with pytest.raises(ZeroDivisionError):  # (a kernel that fails otherwise is not hidden)
        lfilter_kernel.lfilter([1.0], [1.0, -0.5], x)

    def wrong_signature(b, a, x):
        raise TypeError("_linear_filter() takes 3 arguments")

    monkeypatch.setattr(lfilter_kernel, "compiled_kernel", lambda: wrong_signature)
    assert lfilter_kernel.lfilter([1.0], [1.0, -0.5], x).tobytes() == lfilter(
        [1.0], [1.0, -0.5], x
    ).tobytes()


def test_flutter_sequences_are_scipy_lfilter_of_the_seeded_draws():
    """generate()'s flutter == the sum of scipy.signal.lfilter over the modes of the tabulated
    coefficients, bit for bit, and the sum over this machine's cont2discrete to 1e-9."""
    n = 220 * 20
    got = generate(DisturbanceSpec(), NSS_TIMING, n, [3]).flutter[0]
    rng = np.random.default_rng([3, 3])  # (flutter source seed, run seed)
    want = np.zeros(n)
    scipy_zoh = np.zeros(n)
    for m in NSS_FLUTTER_MODES:
        w = 2.0 * np.pi * m.f_hz
        numd, dend, _ = cont2discrete(
            ([m.amplitude * 2.0 * m.zeta * w * w], [1.0, 2.0 * m.zeta * w, w * w]),
            NSS_TIMING.sample_time, method="zoh",
        )
        b, a = flutter_coefficients.zoh_filter(m.f_hz, m.zeta, m.amplitude,
                                               NSS_TIMING.sample_time)
        x = rng.standard_normal(n)
        want += lfilter(b, a, x)
        scipy_zoh += lfilter(np.ravel(numd), dend, x)
    assert got.tobytes() == want.tobytes()
    np.testing.assert_allclose(got, scipy_zoh, rtol=0, atol=1e-9 * np.max(np.abs(scipy_zoh)))


def test_kernel_loaded_before_scipy_signal_coexists_with_it():
    """A process that filters first and imports scipy.signal later (a run, then its report)."""
    code = (
        "import sys, numpy as np\n"
        "from hddbench.core.lfilter_kernel import lfilter\n"
        "x = np.random.default_rng(1).standard_normal(5000)\n"
        "y = lfilter([0.0, 0.2, 0.1], [1.0, -1.5, 0.7], x)\n"
        "assert 'scipy.signal' not in sys.modules\n"
        "import scipy.signal\n"
        "assert scipy.signal.lfilter([0.0, 0.2, 0.1], [1.0, -1.5, 0.7], x).tobytes() == "
        "y.tobytes()\n"
        "assert lfilter([0.0, 0.2, 0.1], [1.0, -1.5, 0.7], x).tobytes() == y.tobytes()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
