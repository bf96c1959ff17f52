"""Tests of hddbench.controllers.cra and cra_pid against the CRA-PID paper's printed numbers.

"To the printed digits" means within half a unit of the last printed digit
(``Decimal(printed).as_tuple().exponent``); "to 4 significant digits" means within half a unit
of the 4th significant digit of the printed value (or of its last digit when fewer are printed).
"""

from __future__ import annotations

import doctest
import json
import warnings
from decimal import Decimal

import control
import numpy as np
import pytest
from pydantic import ValidationError
from scipy.signal import cont2discrete

import hddbench.controllers.cra_pid as cra
from hddbench.controllers.baseline import benchmark_notch_stage
from hddbench.controllers.cra_pid import (
    CraPidConfig,
    CraPidWarning,
    PidGains,
    adjust_polynomial,
    characteristic_ratios,
    closed_loop_polynomial,
    design,
    design_model,
    lipatov_sokolov,
    solve_pid,
    target_polynomial,
    time_constant,
    tustin,
)
from hddbench.core.controller import tf_to_ss
from hddbench.errors import ConfigError, DesignError
from hddbench.problems.nss_common.plants import NSS_TIMING, Plant, PlantSet, load_plant_set

TAU = 0.0016
ALPHA = [1.2, 6.0, 6.0]
TS = 60.0 / 7200.0 / 220.0

# The paper's printed results (eqs. (36), (37), (39), (40) and the gains in section V).
EQ36 = ["1", "2.70e4", "1.21e8", "9.11e10", "5.69e13"]
PAPER = {
    1.0: {
        "gains": {"Kp": "8.1332e-4", "Ki": "0.5753", "Kd": "1.0423e-6", "A": "2.6435e4"},
        "num": ["0.01918", "-0.0378", "0.01863"],
        "den": ["1", "-1.333", "0.3328"],
    },
    1.25: {
        "gains": {"Kp": "0.0017", "Ki": "1.1120", "Kd": "1.7132e-6", "A": "5.2169e4"},
        "num": ["0.04665", "-0.09157", "0.04497"],
        "den": ["1", "-1.006", "0.00601"],
    },
}


def within_printed(value: float, printed: str, units: float = 0.5) -> bool:
    """|value - printed| <= units * (unit of the last printed digit), with float slack."""
    ref = float(printed)
    unit = 10.0 ** Decimal(printed).as_tuple().exponent
    return abs(value - ref) <= units * unit * (1.0 + 1e-9) + 1e-12 * abs(ref)


def within_significant(value: float, printed: str, digits: int = 4) -> bool:
    """Agreement to ``digits`` significant digits (at most the number printed)."""
    ref = float(printed)
    d = min(digits, len(Decimal(printed).as_tuple().digits))
    unit = 10.0 ** (np.floor(np.log10(abs(ref))) - (d - 1))
    return abs(value - ref) <= 0.5 * unit * (1.0 + 1e-9)


def cfg(**kw) -> CraPidConfig:
    base = {"kind": "cra-pid", "tau": TAU, "alpha": ALPHA}
    base.update(kw)
    return CraPidConfig(**base)


def second_order_set(p1: float, p0: float, q1: float, q0: float) -> PlantSet:
    """``(p1 s + p0)/(s^2 + q1 s + q0)`` as a one-case plant set at the benchmark's timing."""
    A = np.array([[0.0, 1.0], [-q0, -q1]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[p0, p1]])
    plant = Plant(A, B, C, 0.0, 1.0, "test-2nd-order")
    return PlantSet("test", (plant,), NSS_TIMING, plant)


@pytest.fixture(scope="module")
def nss_v1() -> PlantSet:
    return load_plant_set("nss-v1")


@pytest.fixture(scope="module")
def eq34() -> PlantSet:
    return load_plant_set("cra-2nd-order")


def test_docstring_examples_run():
    import hddbench.controllers.cra as cra_method

    for module in (cra, cra_method):
        assert doctest.testmod(module, raise_on_error=False).failed == 0
    assert doctest.testmod(cra_method, raise_on_error=False).attempted >= 4


# --------------------------------------------------------------------------------- ratios


def truncates_to(value: float, printed: str) -> bool:
    """``printed`` is ``value`` (> 0) cut off after its last printed digit."""
    ref = float(printed)
    unit = 10.0 ** Decimal(printed).as_tuple().exponent
    return ref * (1.0 - 1e-12) <= value < ref + unit


def test_target_polynomial_eq36():
    """Eq. (36) is printed truncated to 3 digits: a0 = 5.6953e13 is shown as 5.69e+13."""
    t = target_polynomial(TAU, ALPHA)
    assert all(truncates_to(v, p) for v, p in zip(t, EQ36, strict=True)), t
    assert [within_printed(v, p) for v, p in zip(t, EQ36, strict=True)] == [True] * 4 + [False]
    np.testing.assert_allclose(t, [1.0, 2.7e4, 1.215e8, 9.1125e10, 5.6953125e13], rtol=1e-14)


def test_target_polynomial_matches_literal_eq32():
    rng = np.random.default_rng(0)
    for n in (2, 3, 4, 6):
        al = rng.uniform(1.1, 5.0, n - 1)
        tau = rng.uniform(1e-4, 1e-1)
        # eq. (32): a_i = a_0 tau^i / (alpha_{i-1} alpha_{i-2}^2 ... alpha_1^{i-1}), a_0 = 1
        a = [tau**i / np.prod([al[j - 1] ** (i - j) for j in range(1, i)]) for i in range(n + 1)]
        literal = np.array(a[::-1]) / a[n]
        got = target_polynomial(tau, al)
        np.testing.assert_allclose(got, literal, rtol=1e-12)
        np.testing.assert_allclose(characteristic_ratios(got), al, rtol=1e-12)
        assert time_constant(got) == pytest.approx(tau, rel=1e-12)


def test_characteristic_ratios_definition():
    # eq. (6) on an arbitrary positive polynomial, highest power first
    a4, a3, a2, a1, a0 = 2.0, 3.0, 5.0, 7.0, 11.0
    np.testing.assert_allclose(
        characteristic_ratios([a4, a3, a2, a1, a0]),
        [a1**2 / (a0 * a2), a2**2 / (a1 * a3), a3**2 / (a2 * a4)],
    )
    assert time_constant([a4, a3, a2, a1, a0]) == pytest.approx(a1 / a0)


# --------------------------------------------------------------------------------- scaling


def test_paper_eq39_is_the_literal_exponent_table_and_equals_damping():
    t = target_polynomial(TAU, ALPHA)
    k = 1.25
    eq39 = adjust_polynomial(t, k, "paper-eq39")
    np.testing.assert_allclose(eq39, t * k ** np.array([0, 3, 5, 6, 6]), rtol=1e-15)
    np.testing.assert_allclose(adjust_polynomial(t, k, "damping"), eq39, rtol=1e-15)
    # damping: ratios times k, tau kept
    np.testing.assert_allclose(characteristic_ratios(eq39), np.array(ALPHA) * k, rtol=1e-12)
    assert time_constant(eq39) == pytest.approx(TAU, rel=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_time_and_damping_scaling_general_n(n):
    al = np.linspace(1.5, 3.0, n - 1)
    t = target_polynomial(TAU, al)
    k = 1.7
    timed = adjust_polynomial(t, k, "time")  # eqs. (21)-(23)
    np.testing.assert_allclose(characteristic_ratios(timed), al, rtol=1e-12)
    assert time_constant(timed) == pytest.approx(TAU / k, rel=1e-12)
    np.testing.assert_allclose(
        np.sort_complex(np.roots(timed)), np.sort_complex(k * np.roots(t)), rtol=1e-8
    )
    damped = adjust_polynomial(t, k, "damping")  # eq. (28), corrected
    np.testing.assert_allclose(characteristic_ratios(damped), k * al, rtol=1e-12)
    assert time_constant(damped) == pytest.approx(TAU, rel=1e-12)
    np.testing.assert_array_equal(adjust_polynomial(t, 1.0, "time"), t)


# --------------------------------------------------------------------------------- Lipatov-Sokolov


def test_lipatov_sokolov_satisfied():
    conds = lipatov_sokolov(ALPHA)
    assert [(c.equation, c.index) for c in conds] == [(15, 1), (15, 2), (16, 2)]
    assert [c.holds for c in conds] == [True, True, True]
    assert conds[0].lhs == pytest.approx(np.sqrt(1.2 * 6.0))
    assert conds[2].rhs == pytest.approx(1.12374 * (1 / 6.0 + 1 / 1.2))


def test_lipatov_sokolov_violated_and_only_sufficient():
    # eq. (16) fails although eq. (15) holds, and the polynomial is still Hurwitz
    conds = lipatov_sokolov([1.0, 2.2, 1.0])
    assert [c.holds for c in conds] == [True, True, False]
    assert np.all(np.roots(target_polynomial(TAU, [1.0, 2.2, 1.0])).real < 0)
    # everything fails, and this one is unstable (alpha_2 < 1/alpha_1 + 1/alpha_3)
    bad = [1.2, 1.0, 1.5]
    assert [c.holds for c in lipatov_sokolov(bad)] == [False, False, False]
    assert np.max(np.roots(target_polynomial(TAU, bad)).real) > 0
    # other n: n = 2 has none, n = 5 has eq. (15) i=1..3 and eq. (16) i=2..3
    assert lipatov_sokolov([2.0]) == ()
    five = lipatov_sokolov([2.0, 2.0, 2.0, 2.0])
    assert [(c.equation, c.index) for c in five] == [(15, 1), (15, 2), (15, 3), (16, 2), (16, 3)]


def test_eq16_bound_is_the_hurwitz_test_for_n4():
    """For n = 4, alpha_2 > 1/alpha_1 + 1/alpha_3 (eq. (17) read with alpha_{i-1}) iff Hurwitz."""
    rng = np.random.default_rng(2)
    for al in rng.uniform(0.3, 4.0, (200, 3)):
        star = 1.0 / al[0] + 1.0 / al[2]
        if abs(al[1] - star) < 1e-3:
            continue
        stable = np.max(np.roots(target_polynomial(1.0, al)).real) < 0
        assert stable == (al[1] > star)


def test_design_warns_when_conditions_fail(nss_v1):
    with pytest.warns(CraPidWarning) as rec:
        ctrl = design(cfg(alpha=[1.2, 1.0, 1.5], notch=False), nss_v1)
    assert len(rec) == 3 and "Lipatov-Sokolov" in str(rec[0].message)
    info = ctrl.info
    # conditions fail, the target is not Hurwitz, and (here) Kp comes out negative
    assert len(info["warnings"]) == 3
    assert "Lipatov-Sokolov" in info["warnings"][0] and "not Hurwitz" in info["warnings"][1]
    assert "Kp <= 0" in info["warnings"][2]
    assert any("not Hurwitz" in str(w.message) for w in rec)
    assert [c["holds"] for c in info["lipatov_sokolov"]] == [False, False, False]


# --------------------------------------------------------------------------------- paper numbers


@pytest.mark.parametrize("k", [1.0, 1.25])
def test_gains_on_nss_v1_pn_to_4_significant_digits(nss_v1, k):
    with warnings.catch_warnings():
        warnings.simplefilter("error", CraPidWarning)
        ctrl = design(cfg(k=k), nss_v1)
    got = ctrl.info["parameters"]
    for key, printed in PAPER[k]["gains"].items():
        assert within_significant(got[key], printed), (key, got[key], printed)
    assert ctrl.info["solver"] == "closed-form"
    assert ctrl.info["design_model"]["p1_treated_as_zero"] is True
    assert ctrl.info["design_model"]["delay_ignored_s"] == pytest.approx(1e-5)
    assert ctrl.info["warnings"] == []


@pytest.mark.parametrize("k", [1.0, 1.25])
def test_gains_and_gcz_on_eq34_to_every_printed_digit(eq34, k):
    """The paper's own rounded model, eq. (34), reproduces every printed digit."""
    info = design(cfg(k=k), eq34).info
    for key, printed in PAPER[k]["gains"].items():
        assert within_printed(info["parameters"][key], printed), (key, info["parameters"][key])
    num, den = info["discrete"]["num"], info["discrete"]["den"]
    assert all(within_printed(v, p) for v, p in zip(num, PAPER[k]["num"], strict=True)), num
    assert all(within_printed(v, p) for v, p in zip(den, PAPER[k]["den"], strict=True)), den


@pytest.mark.parametrize("k", [1.0, 1.25])
def test_gcz_on_nss_v1_pn(nss_v1, k):
    """From the exact Pn, Gc(z) is within one unit of the last printed digit.

    The paper computed with eq. (34)'s rounded plant: from the exact Pn the s^2 numerator
    coefficient for k = 1 is 0.019185 (printed 0.01918) and the z term for k = 1.25 is
    -0.091576 (printed -0.09157), 0.55 units off; every other printed digit is reproduced.
    """
    info = design(cfg(k=k), nss_v1).info
    num, den = info["discrete"]["num"], info["discrete"]["den"]
    assert info["discrete"]["dt"] == pytest.approx(TS, rel=1e-15)
    assert all(within_printed(v, p, 1.0) for v, p in zip(num, PAPER[k]["num"], strict=True))
    assert all(within_printed(v, p) for v, p in zip(den, PAPER[k]["den"], strict=True)), den
    odd = 0 if k == 1.0 else 1
    assert [within_printed(v, p) for v, p in zip(num, PAPER[k]["num"], strict=True)] == [
        i != odd for i in range(3)
    ]


def test_numbers_we_assert_exactly(nss_v1):
    """Our own values on nss-v1's Pn, to 1e-9 (regression guard)."""
    p1 = design(cfg(), nss_v1).info["parameters"]
    assert [p1[x] for x in ("Kp", "Ki", "Kd", "A")] == pytest.approx(
        [8.133552948e-4, 0.5753182020, 1.042344026e-6, 26434.51332], rel=1e-9
    )
    p2 = design(cfg(k=1.25), nss_v1).info["parameters"]
    assert [p2[x] for x in ("Kp", "Ki", "Kd", "A")] == pytest.approx(
        [1.672588364e-3, 1.112059256, 1.713214095e-6, 52168.88832], rel=1e-9
    )


# --------------------------------------------------------------------------------- python-control


def closed_loop_denominator_with_control(info: dict, plant: Plant) -> np.ndarray:
    num, den = plant.transfer_function()
    gp = control.tf(num, den)
    gc = control.tf(info["continuous"]["num"], info["continuous"]["den"])
    loop = control.feedback(gc * gp, 1)
    d = np.trim_zeros(np.asarray(loop.den[0][0], float), "f")
    return d / d[0]


def test_closed_loop_matches_target_p1_zero(nss_v1):
    for k in (1.0, 1.25):
        info = design(cfg(k=k), nss_v1).info
        d = closed_loop_denominator_with_control(info, nss_v1.nominal)
        target = np.asarray(info["target_polynomial"])
        assert d.size == 5
        np.testing.assert_allclose(d, target, rtol=1e-9, atol=0)
        np.testing.assert_allclose(info["characteristic_ratios_achieved"], np.array(ALPHA) * k)
        assert info["time_constant_achieved"] == pytest.approx(TAU, rel=1e-9)


@pytest.mark.parametrize("f_zero_hz", [3000.0, -3000.0])  # LHP zero, and a non-minimum-phase one
def test_closed_loop_matches_target_substantial_p1(f_zero_hz):
    p0, q1, q0 = 3.745e9, 565.5, 3.198e5
    p1 = p0 / (2.0 * np.pi * f_zero_hz)
    plants = second_order_set(p1, p0, q1, q0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CraPidWarning)  # all gains positive, A > 0 here
        ctrl = design(cfg(notch=False), plants)
    info = ctrl.info
    assert info["solver"] == "general"
    assert info["design_model"]["p1_treated_as_zero"] is False
    assert info["design_model"]["num"][0] == pytest.approx(p1, rel=1e-9)
    d = closed_loop_denominator_with_control(info, plants.nominal)
    np.testing.assert_allclose(d, info["target_polynomial"], rtol=1e-9, atol=0)
    poles = np.array([complex(*p) for p in info["closed_loop_poles"]])
    np.testing.assert_allclose(
        np.sort_complex(poles), np.sort_complex(np.roots(info["target_polynomial"])), rtol=1e-7
    )
    with pytest.raises(DesignError, match="closed-form"):
        design(cfg(solver="closed-form"), plants)


def test_general_solver_agrees_with_closed_form_on_pn(nss_v1):
    a = design(cfg(solver="closed-form", notch=False), nss_v1).info["parameters"]
    b = design(cfg(solver="general", notch=False), nss_v1).info["parameters"]
    for key in ("Kp", "Ki", "Kd", "A"):
        assert b[key] == pytest.approx(a[key], rel=1e-12)


def test_solve_pid_non_monic_plant_and_eq33():
    t = target_polynomial(TAU, ALPHA)
    num, den = (2.0e5, 3.745e9), (1.0, 565.5, 3.198e5)
    g1 = solve_pid(t, num, den)
    g3 = solve_pid(t, [3 * v for v in num], [3 * v for v in den])  # same plant, q2 = 3
    for x in ("Kp", "Ki", "Kd", "A"):
        assert getattr(g3, x) == pytest.approx(getattr(g1, x), rel=1e-12)
    # eq. (33) as printed == s(s + A) D(s) + Nc(s) Np(s)
    cn, cd = g1.transfer_function()
    direct = np.polyadd(np.polymul(cd, den), np.polymul(cn, num))
    np.testing.assert_allclose(closed_loop_polynomial(g1, num, den), direct, rtol=1e-14)


def test_unusual_solution_warns():
    # a slow LHP zero (300 Hz) makes A < 0 and every gain negative: allowed, but warned
    plants = second_order_set(3.745e9 / (2 * np.pi * 300.0), 3.745e9, 565.5, 3.198e5)
    with pytest.warns(CraPidWarning) as rec:
        info = design(cfg(notch=False), plants).info
    assert "derivative-filter pole" in str(rec[0].message) and "Kp, Ki, Kd" in str(rec[1].message)
    assert info["parameters"]["A"] < 0
    assert len(info["warnings"]) == 2


# --------------------------------------------------------------------------------- controller


def test_info_is_complete_and_json(nss_v1):
    ctrl = design(cfg(), nss_v1)
    assert ctrl.kind == "cra-pid" and ctrl.name == "cra-pid"
    assert ctrl.sample_time == nss_v1.timing.sample_time
    info = json.loads(json.dumps(ctrl.info))
    for key in (
        "parameters", "continuous", "discrete", "target_polynomial", "closed_loop_poles",
        "characteristic_ratios_achieved", "time_constant_achieved", "lipatov_sokolov",
        "warnings", "design_model",
    ):
        assert key in info, key
    assert set(info["parameters"]) >= {"Kp", "Ki", "Kd", "A", "tau", "alpha", "k", "scaling"}
    assert info["parameters"]["scaling"] == "paper-eq39"
    assert all(len(p) == 2 for p in info["closed_loop_poles"])


def test_notch_false_is_exactly_the_tustin_pid(nss_v1):
    ctrl = design(cfg(notch=False), nss_v1)
    assert ctrl.hold.segments == (1.0,)
    info = ctrl.info
    gc = control.tf(info["continuous"]["num"], info["continuous"]["den"])
    gz = control.c2d(gc, TS, "tustin")
    f = np.array([10.0, 120.0, 1e3, 3e3, 8e3, 13e3])
    z = np.exp(2j * np.pi * f * TS)
    np.testing.assert_allclose(ctrl.frequency_response(f)[0], gz(z), rtol=1e-9)
    cont = (info["continuous"]["num"], info["continuous"]["den"])
    nd, dd, _ = cont2discrete(cont, TS, "bilinear")
    np.testing.assert_allclose(info["discrete"]["num"], np.squeeze(nd), rtol=1e-10)
    np.testing.assert_allclose(info["discrete"]["den"], dd, rtol=1e-10, atol=1e-15)


def test_prewarp(nss_v1):
    f_p = 3000.0
    ctrl = design(cfg(notch=False, prewarp_hz=f_p), nss_v1)
    info = ctrl.info
    gc = control.tf(info["continuous"]["num"], info["continuous"]["den"])
    gz = control.c2d(gc, TS, "tustin", prewarp_frequency=2 * np.pi * f_p)
    f = np.array([50.0, 900.0, f_p, 9e3])
    z = np.exp(2j * np.pi * f * TS)
    np.testing.assert_allclose(ctrl.frequency_response(f)[0], gz(z), rtol=1e-9)
    # exact match of the continuous response at the prewarp frequency only
    exact = gc(2j * np.pi * f_p)
    assert ctrl.frequency_response([f_p])[0, 0] == pytest.approx(exact, rel=1e-9)
    plain = design(cfg(notch=False), nss_v1).frequency_response([f_p])[0, 0]
    assert abs(plain - exact) > 1e-3 * abs(exact)
    with pytest.raises(ConfigError, match="Nyquist"):
        design(cfg(prewarp_hz=20e3), nss_v1)


def test_notch_stage_follows_pid_at_half_period(nss_v1):
    ctrl = design(cfg(), nss_v1)
    assert ctrl.hold.segments == (0.5, 0.5)
    assert ctrl.order == 2 + 8
    numz, denz = ctrl.info["discrete"]["num"], ctrl.info["discrete"]["den"]
    a1, b1, c1, d1 = tf_to_ss(numz, denz)
    a2, b2, c2, d2 = benchmark_notch_stage()
    # first segment: the notch's feedthrough D2 on the PID output
    assert ctrl.D[0, 0] == pytest.approx(d2[0, 0] * numz[0], rel=1e-12)
    # time domain: PID at Ts, output held, notch at Ts/2
    rng = np.random.default_rng(1)
    e = rng.standard_normal(60)
    x, nn = np.zeros((2, 1)), np.zeros((8, 1))
    ref = []
    for ek in e:
        u = (c1 @ x + d1 * ek)[0, 0]
        x = a1 @ x + b1 * ek
        for _ in range(2):
            ref.append((c2 @ nn + d2 * u)[0, 0])
            nn = a2 @ nn + b2 * u
    xl = np.zeros((ctrl.order, 1))
    out = []
    for ek in e:
        out.extend((ctrl.C @ xl + ctrl.D * ek)[:, 0])
        xl = ctrl.A @ xl + ctrl.B * ek
    np.testing.assert_allclose(out, ref, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "bad",
    [
        {"tau": 0.0}, {"tau": -1e-3}, {"alpha": [1.2, 0.0, 6.0]}, {"alpha": [1.2, -6.0, 6.0]},
        {"k": 0.0}, {"k": -1.25}, {"k": float("inf")}, {"alpha": [1.2, 6.0]},
        {"alpha": [1.2, 6.0, 6.0, 6.0]}, {"scaling": "speed"}, {"solver": "newton"},
        {"prewarp_hz": 0.0}, {"kind": "pid"}, {"tua": 0.0016},
    ],
)
def test_config_rejects(bad):
    with pytest.raises(ValidationError):
        cfg(**bad)


def test_config_alpha_length_message():
    with pytest.raises(ValidationError, match="exactly 3 characteristic ratios"):
        cfg(alpha=[1.2, 6.0])


def test_function_level_errors():
    with pytest.raises(ConfigError, match="tau"):
        target_polynomial(0.0, ALPHA)
    with pytest.raises(ConfigError, match="alpha_2"):
        target_polynomial(TAU, [1.2, -6.0, 6.0])
    with pytest.raises(ConfigError, match="at least one"):
        target_polynomial(TAU, [])
    t = target_polynomial(TAU, ALPHA)
    for k in (0.0, -1.0, float("inf"), float("nan")):
        with pytest.raises(ConfigError, match="k must be"):
            adjust_polynomial(t, k)
    with pytest.raises(ConfigError, match="n = 4"):
        adjust_polynomial(target_polynomial(TAU, [2.0, 2.0, 2.0, 2.0]), 1.1, "paper-eq39")
    with pytest.raises(ConfigError, match="coefficients > 0"):
        characteristic_ratios([1.0, -2.0, 3.0])
    with pytest.raises(DesignError, match="degree 3"):
        solve_pid(target_polynomial(TAU, [2.0, 2.0]), (0.0, 1e9), (1.0, 500.0, 3e5))
    with pytest.raises(DesignError, match="degree 5"):
        solve_pid(target_polynomial(TAU, [2.0] * 4), (0.0, 1e9), (1.0, 500.0, 3e5))
    with pytest.raises(DesignError, match="p1 = 0"):
        solve_pid(t, (1e5, 1e9), (1.0, 500.0, 3e5), "closed-form")
    with pytest.raises(ConfigError, match="Nyquist"):
        tustin([1.0], [1.0, 1.0], TS, prewarp_hz=1.0 / TS)
    # a bypassed (unvalidated) config still meets the function-level checks
    raw = CraPidConfig.model_construct(kind="cra-pid", tau=-1.0, alpha=ALPHA, k=1.0,
                                       scaling="paper-eq39", prewarp_hz=None, notch=True,
                                       solver="auto", name="x")
    with pytest.raises(ConfigError, match="tau"):
        design(raw, load_plant_set("cra-2nd-order"))


def test_design_model_not_second_order(nss_v1):
    full = nss_v1[0]  # 7 modes: 14 states
    with pytest.raises(DesignError, match="order 14"):
        design(cfg(), PlantSet("x", (full,), NSS_TIMING, full))
    first = Plant(np.array([[-100.0]]), np.array([[1.0]]), np.array([[1e6]]), 0.0, label="lag")
    with pytest.raises(DesignError, match="order 1"):
        design_model(first, 1e4)


def test_design_model_degenerate_plants():
    with pytest.raises(DesignError, match="zero at s = 0"):
        design(cfg(), second_order_set(1e5, 0.0, 565.5, 3.198e5))
    # (s + 100) / ((s + 100)(s + 465.5)): a pole-zero cancellation
    p0 = 1e9
    with pytest.raises(DesignError, match="cancels"):
        design(cfg(), second_order_set(p0 / 100.0, p0, 565.5, 100.0 * 465.5))


def test_pid_gains_transfer_function():
    g = PidGains(Kp=2.0, Ki=3.0, Kd=5.0, A=7.0)
    num, den = g.transfer_function()
    assert num == [2.0 + 5.0 * 7.0, 3.0 + 2.0 * 7.0, 3.0 * 7.0] and den == [1.0, 7.0, 0.0]
    s = 1j * 11.0
    assert np.polyval(num, s) / np.polyval(den, s) == pytest.approx(
        2.0 + 3.0 / s + 5.0 * 7.0 * s / (s + 7.0)
    )


def _cra_experiment(k: float, sensor_scale: float) -> dict:
    return {"name": "cra-study", "plant": "nss-v1",
            "disturbances": {"sensor": {"scale": sensor_scale}},
            "controller": {"kind": "cra-pid", "name": "c", "plant": "nss-v1", "tau": TAU,
                           "alpha": list(ALPHA), "k": k, "scaling": "paper-eq39",
                           "notch": True},
            "simulation": {"revolutions": 1000, "seeds": 1, "seed": 0,
                           "intersample_points": 1}}


def test_cra_table_offset_is_one_sensor_noise_intensity():
    """benchmarks/study_cra_table.py's finding, by the predictor on the nominal case.

    As specified (sensor 1-sigma 1.5e-2 track) NRPE 3sigma is 7.6 % (k = 1) and 10.1 % (k =
    1.25) below the paper's 9.95 / 8.94 %TP; one sensor-noise scale, 1.263 (1.9e-2 track),
    puts both within 0.6 % (the study: no single torque or flutter scale fits both gains).
    """
    from hddbench.api import predict

    paper = {1.0: 9.95, 1.25: 8.94}
    for k, target in paper.items():
        spec = predict(_cra_experiment(k, 1.0), cases="0").metrics["cases"][0]["nrpe_3sigma"]
        fit = predict(_cra_experiment(k, 1.263), cases="0").metrics["cases"][0]["nrpe_3sigma"]
        assert 0.07 < 1 - spec / target < 0.11
        assert abs(fit / target - 1) < 0.007
