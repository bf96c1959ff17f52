"""Plants: Pn to 4 digits, modal frequencies of every perturbed model, frequency responses."""

from __future__ import annotations

import control
import numpy as np
import pytest

from hddbench.errors import ConfigError
from hddbench.problems.nss_common.plants import (
    NSS_V1_FN_ROWS,
    NSS_V1_GAIN_ROWS,
    NSS_V1_MODES,
    NSS_V2_FN_ROWS,
    NSS_V2_GAIN_ROWS,
    NSS_V2_MODES,
    NSS_V2_ZETA_ROWS,
    load_plant_set,
    plant_set_names,
)


def _modal_frequencies_hz(plant):
    """Natural frequencies |lambda| / 2 pi of the plant's poles, one per mode, sorted."""
    lam = np.linalg.eigvals(plant.A)
    lam = lam[np.imag(lam) >= 0]
    return np.sort(np.abs(lam) / (2 * np.pi))


def test_pn_v1_matches_cra_eq34_to_4_digits(nss_v1):
    num, den = nss_v1.nominal.transfer_function()
    den = den / den[0]
    np.testing.assert_allclose(num[-1] / 1, 3.7449e9, rtol=5e-5)
    assert abs(num[-2]) < 1e-6 * num[-1]  # the s-term of eq. (34) is round-off
    np.testing.assert_allclose(den[1:], [565.49, 3.1978e5], rtol=5e-5)
    assert nss_v1.nominal.delay == pytest.approx(1e-5)


def test_v1_thirty_cases_in_toolbox_order(nss_v1):
    assert len(nss_v1) == 30
    assert [p.loop_gain for p in nss_v1][:3] == [1.0, 1.1, 0.9]
    assert [p.model for p in nss_v1][::3] == list(range(1, 11))
    assert nss_v1[0].label == "m01 k+0%"


@pytest.mark.parametrize("model", range(10))
def test_v1_perturbed_modal_frequencies(nss_v1, model):
    fn_row, gain_row = divmod(model, 2)
    plant = nss_v1[3 * model]
    expected = [f * (1 + d / 100) for f, d in zip(NSS_V1_MODES.fn_hz, NSS_V1_FN_ROWS[fn_row])]
    np.testing.assert_allclose(_modal_frequencies_hz(plant), np.sort(expected), rtol=1e-10)
    # the gain row flips the 3000 / 5000 Hz modes' sign (-200 %)
    b = plant.B[1::2, 0] / plant.B[1, 0]
    gains = [g * (1 + d / 100) for g, d in zip(NSS_V1_MODES.gain, NSS_V1_GAIN_ROWS[gain_row])]
    np.testing.assert_allclose(b, gains, rtol=1e-12)


def test_v2_eighteen_models_with_gain_fastest():
    v2 = load_plant_set("nss-v2")
    assert len(v2) == 54
    for m in range(18):
        fn_row, rest = divmod(m, 6)
        zeta_row, gain_row = divmod(rest, 2)
        plant = v2[3 * m]
        assert plant.parameters["fn_row"] == fn_row + 1
        assert plant.parameters["zeta_row"] == zeta_row + 1
        assert plant.parameters["gain_row"] == gain_row + 1
        fn = [f * (1 + d / 100) for f, d in zip(NSS_V2_MODES.fn_hz, NSS_V2_FN_ROWS[fn_row])]
        np.testing.assert_allclose(_modal_frequencies_hz(plant), np.sort(fn), rtol=1e-10)
        # damping of each mode from its 2x2 block: A[1,1] = -2 zeta wn
        zeta = [z * (1 + d / 100) for z, d in zip(NSS_V2_MODES.zeta, NSS_V2_ZETA_ROWS[zeta_row])]
        wn = 2 * np.pi * np.asarray(fn)
        np.testing.assert_allclose(-np.diag(plant.A)[1::2] / (2 * wn), zeta, rtol=1e-12)
        gains = [g * (1 + d / 100) for g, d in zip(NSS_V2_MODES.gain, NSS_V2_GAIN_ROWS[gain_row])]
        np.testing.assert_allclose(plant.B[1::2, 0] / (1 / 1e-3 / 2.54e-7), gains, rtol=1e-12)


def test_frequency_response_includes_delay_and_loop_gain(nss_v1):
    plant = nss_v1[1]  # model 1, loop gain 1.1
    f = np.array([10.0, 1e3, 4.1e3, 1.2e4])
    sys = control.ss(plant.A, plant.B, plant.C, 0)
    ref = (
        np.array([sys(2j * np.pi * fi) for fi in f]).ravel() * 1.1 * np.exp(-2j * np.pi * f * 1e-5)
    )
    np.testing.assert_allclose(plant.frequency_response(f), ref, rtol=1e-10)


def test_double_integrator_and_cra_model():
    di = load_plant_set("double-integrator")
    assert di.timing.sample_rate_hz == pytest.approx(1e4)
    resp = di[0].frequency_response([100.0])[0] * np.exp(2j * np.pi * 100 * di[0].delay)
    assert resp == pytest.approx(-(1e4**2) / (2 * np.pi * 100) ** 2)
    cra = load_plant_set("cra-2nd-order")
    num, den = cra.nominal.transfer_function()
    np.testing.assert_allclose(num[-1], 3.745e9, rtol=1e-12)
    np.testing.assert_allclose(den, [1, 565.5, 3.198e5])
    np.testing.assert_allclose(cra.nominal.C, [[3.745e9, 1.137e-13]])  # p0 + p1 s, eq. (34)


def test_unknown_plant_set_suggests_a_name():
    with pytest.raises(ConfigError, match="did you mean 'nss-v2'"):
        load_plant_set("nss-v3")
    assert {"nss-v1", "nss-v2", "cra-2nd-order", "double-integrator"} <= set(plant_set_names())
