"""Loop analysis against independent references written here.

References: (a) python-control ``stability_margins`` on ``c2d(plant with delay) * controller``,
the delayed ZOH discretisation built in this file from a block matrix exponential (python-control
has no fractional-delay c2d); (b) the closed loop's spectral radius at the gain scaled by the gain
margin (must be exactly 1); (c) the modified z-transform for the intersample response; (d) a long
simulation whose PES spectrum must match ``|S|^2`` times the disturbance spectra within 1 dB.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import control
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.signal import cont2discrete, freqz

from hddbench.controllers.baseline import NSS_DEMO_PID_DEN, NSS_DEMO_PID_NUM
from hddbench.core.analysis import (
    ANALYSIS_METRICS,
    RunAnalysis,
    analyse_case,
    closed_loop_response,
    frequency_grid,
    hold_impulse_response,
    loop_transfer,
    stability_margins,
    welch_psd,
)
from hddbench.core.controller import Controller, HoldSchedule
from hddbench.core.loop import close_loop
from hddbench.core.simulate import simulate_loops
from hddbench.problems.nss_common.disturbances import (
    NSS_FLUTTER_MODES,
    DisturbanceSpec,
    SourceSettings,
    generate,
)
from hddbench.problems.nss_common.plants import load_plant_set

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


# ------------------------------------------------------------------------ references (test-only)
def _gamma(A, B, t):
    """(e^{At}, int_0^t e^{As} ds B) from one block exponential."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * t)
    return E[:n, :n], E[:n, n:]


def _delayed_zoh(plant, Ts):
    """ZOH discretisation with input delay 0 <= Td < Ts, state [x; u[k-1]] (Franklin-Powell)."""
    A, B, C, Td = plant.A, plant.B * plant.loop_gain, plant.C, plant.delay
    n = A.shape[0]
    Phi, _ = _gamma(A, B, Ts)
    P1, G1 = _gamma(A, B, Td)
    P0, G0 = _gamma(A, B, Ts - Td)
    Ad = np.block([[Phi, P0 @ G1], [np.zeros((1, n + 1))]])
    Bd = np.vstack([G0, [[1.0]]])
    return Ad, Bd, np.hstack([C, [[0.0]]])


def _output_at(plant, Ts, t):
    """Rows (C_t, D_t) with y(k Ts + t) = C_t [x; u[k-1]] + D_t u[k] (modified z-transform)."""
    A, B, C, Td = plant.A, plant.B * plant.loop_gain, plant.C, plant.delay
    Et, Gt = _gamma(A, B, t)
    if t <= Td:
        return np.hstack([C @ Et, C @ Gt]), np.zeros((1, 1))
    Pd, Gd = _gamma(A, B, Td)
    Pr, Gr = _gamma(A, B, t - Td)
    return np.hstack([C @ Et, C @ Pr @ Gd]), C @ Gr


def _pid(Ts):
    return Controller.from_transfer_function(NSS_DEMO_PID_NUM, NSS_DEMO_PID_DEN, Ts)


def _pc_loop(plant, Ts):
    Ad, Bd, Cd = _delayed_zoh(plant, Ts)
    return control.ss(Ad, Bd, Cd, 0, Ts) * control.tf(list(NSS_DEMO_PID_NUM),
                                                       list(NSS_DEMO_PID_DEN), Ts)


def _rel(a, b):
    return abs(a - b) / abs(b)


# ------------------------------------------------------------------------ frequency responses
def test_schur_response_matches_lu_solves(nss_v1, demo_controller):
    L = loop_transfer(nss_v1[4], demo_controller, nss_v1.timing)
    f = np.geomspace(1.0, L.nyquist_hz, 400)
    z = np.exp(2j * np.pi * f * L.sample_time)
    ref = np.array([(L.C @ np.linalg.solve(zk * np.eye(L.order) - L.A, L.B))[0, 0] for zk in z])
    assert np.max(np.abs(L.siso(f) - ref) / np.abs(ref)) < 1e-9
    assert L(f).shape == (1, 1, f.size)


# ------------------------------------------------------------------------ (a) python-control
@pytest.mark.parametrize("plant_set,index", [("nss-v1-nominal", 0), ("nss-v2-nominal", 0)])
@pytest.mark.parametrize("gain", [0.9, 1.0, 1.1])
def test_single_rate_margins_equal_python_control(plant_set, index, gain):
    ps = load_plant_set(plant_set)
    Ts = ps.timing.sample_time
    plant = ps[index].with_loop_gain(gain)
    m = stability_margins(loop_transfer(plant, _pid(Ts), ps.timing))
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(_pc_loop(plant, Ts), method="poly")
    assert _rel(10 ** (m.gain_margin_db / 20), gm) < 1e-6
    assert _rel(m.phase_margin_deg, pm) < 1e-6
    assert _rel(2 * np.pi * m.phase_crossover_hz, wpc) < 1e-6
    assert _rel(2 * np.pi * m.phase_margin_hz, wgc) < 1e-6
    assert _rel(10 ** (-m.max_sensitivity_db / 20), sm) < 1e-6
    # the peak of |S| is flat: its frequency is defined to ~sqrt(eps)
    assert _rel(2 * np.pi * m.max_sensitivity_hz, wms) < 2e-5
    # delay margin: the extra phase lag w tau at the crossover equals the phase margin
    assert m.delay_margin_s == pytest.approx(pm * np.pi / 180 / wgc, rel=1e-6)


def test_single_rate_crossings_on_the_resonant_plant_match_python_control(nss_v1):
    """Every genuine crossing of the full 7-mode plant under the PID alone (unstable loop).

    python-control's polynomial method also returns spurious double roots where lightly damped
    poles and zeros nearly cancel; keep the roots at which its own system really crosses.
    Nyquist (L(-1) < 0) is a phase crossover python-control does not report.
    """
    Ts = nss_v1.timing.sample_time
    plant = nss_v1[0]
    m = stability_margins(loop_transfer(plant, _pid(Ts), nss_v1.timing))
    sys = _pc_loop(plant, Ts)
    gms, pms, _, wpc, wgc, _ = control.stability_margins(sys, returnall=True, method="poly")
    resp_pc = sys(np.exp(1j * wpc * Ts))
    real = np.abs(resp_pc.imag) < 1e-4 * np.abs(resp_pc)  # spurious roots are off by O(1)
    # w = 0 is a root of Im L for every real system; with the PID's integrator |L| is infinite
    # there, so it is no crossover (whether the polynomial method lists it depends on rounding)
    real &= wpc > 0
    resp_gc = sys(np.exp(1j * wgc * Ts))
    cross = np.abs(np.abs(resp_gc) - 1) < 1e-4
    ref_pc = np.unique(np.round(wpc[real] / (2 * np.pi), 6))
    ref_gc = np.unique(np.round(wgc[cross] / (2 * np.pi), 6))
    ours_pc = [f for f in m.phase_crossovers_hz if f < 0.5 / Ts * (1 - 1e-12)]
    assert len(ours_pc) == ref_pc.size >= 3
    assert len(m.gain_crossovers_hz) == ref_gc.size >= 5
    np.testing.assert_allclose(ours_pc, ref_pc, rtol=1e-6)
    np.testing.assert_allclose(m.gain_crossovers_hz, ref_gc, rtol=1e-6)
    # gain margins to 5e-6: near the lightly damped 3.9 and 8.3 kHz modes |L| moves up to ~30x
    # faster (relative) than f, and either side's crossing is good to ~1e-7 relative, so the two
    # margins differ by up to ~3e-6 depending on the machine's BLAS rounding
    ref_gm = {round(w / (2 * np.pi), 3): g for w, g in zip(wpc[real], gms[real], strict=True)}
    for f, g in zip(m.phase_crossovers_hz, m.gain_margins_db, strict=True):
        if round(f, 3) in ref_gm:
            assert 10 ** (g / 20) == pytest.approx(ref_gm[round(f, 3)], rel=5e-6)
    # the Nyquist crossing: L(-1) real and negative
    assert m.phase_crossovers_hz[-1] == pytest.approx(0.5 / Ts, rel=1e-12)
    assert complex(sys(-1.0)).real < 0


# ------------------------------------------------------------------------ multirate holds
@pytest.mark.parametrize("segments", [(0.5, 0.5), (0.3, 0.7)])
def test_hold_with_equal_rows_equals_single_rate(nss_v1, segments):
    Ts = nss_v1.timing.sample_time
    pid = _pid(Ts)
    lifted = Controller(pid.A, pid.B, np.vstack([pid.C, pid.C]), np.vstack([pid.D, pid.D]), Ts,
                        HoldSchedule(segments))
    plant = nss_v1[3]
    L1 = loop_transfer(plant, pid, nss_v1.timing)
    L2 = loop_transfer(plant, lifted, nss_v1.timing)
    f = np.geomspace(1.0, L1.nyquist_hz, 2000)
    a, b = L1.siso(f), L2.siso(f)
    assert np.max(np.abs(a - b) / np.abs(a)) < 1e-10
    m1, m2 = stability_margins(L1), stability_margins(L2)
    assert m2.gain_margin_db == pytest.approx(m1.gain_margin_db, rel=1e-9)
    assert m2.phase_margin_deg == pytest.approx(m1.phase_margin_deg, rel=1e-9)
    np.testing.assert_allclose(m2.gain_crossovers_hz, m1.gain_crossovers_hz, rtol=1e-9)


def test_open_loop_sensitivity_equals_the_closed_loop(nss_v1, demo_controller):
    """S = 1/(1+L) from the open loop equals the closed loop's r -> PES and sensor -> PES;
    the intersample position at t = 0 is S, and sensor -> y is -T (multirate notch stage)."""
    timing = nss_v1.timing
    plant = nss_v1[7]
    L = loop_transfer(plant, demo_controller, timing)
    lp = close_loop(plant, demo_controller, timing, 4)
    f = np.geomspace(5.0, L.nyquist_hz, 600)
    Lf = L.siso(f)
    S, T = 1 / (1 + Lf), Lf / (1 + Lf)
    R = closed_loop_response(lp, timing.sample_time)(f)
    pos = lp.output_slices["position"].start
    for got, ref in ((R[0, 1], S), (R[0, 0], S), (R[pos, 1], S), (R[pos, 0], -T)):
        assert np.max(np.abs(got - ref) / np.abs(ref)) < 1e-9
    a = analyse_case(plant, demo_controller, timing, loop=lp, f_plot=f)
    np.testing.assert_allclose(a.sensitivity, S, rtol=1e-12)
    # analyse_case gets P_i = 1 - M_i S from the open loop; the closed loop gives it directly
    rows = lp.output_slices["position"]
    ref = R[rows, 1]
    assert np.max(np.abs(a.position - ref) / np.abs(ref)) < 1e-9
    np.testing.assert_allclose(a.position[0], S, rtol=1e-9)
    assert a.max_intersample_sensitivity_db >= a.margins.max_sensitivity_db - 1e-9


# ------------------------------------------------------------------------ (b) spectral radius
@pytest.mark.parametrize("case", [0, 13])
def test_gain_margin_puts_the_multirate_loop_on_the_stability_boundary(nss_v1, demo_controller,
                                                                       case):
    timing = nss_v1.timing
    plant = nss_v1[case]
    m = stability_margins(loop_transfer(plant, demo_controller, timing))
    assert 0 < m.gain_margin_db < 10 and min(m.gain_margins_db) == m.gain_margin_db
    k = 10 ** (m.gain_margin_db / 20)

    def radius(scale):
        p = plant.with_loop_gain(plant.loop_gain * scale)
        return close_loop(p, demo_controller, timing, 1).spectral_radius

    assert radius(k) == pytest.approx(1.0, abs=1e-8)
    assert radius(k * 0.999) < 1.0 < radius(k * 1.001)
    # the closed-loop pole sits at the phase crossover frequency
    p = plant.with_loop_gain(plant.loop_gain * k)
    ev = np.linalg.eigvals(close_loop(p, demo_controller, timing, 1).F)
    top = ev[np.argmax(np.abs(ev))]
    f_pole = abs(np.angle(top)) / (2 * np.pi * timing.sample_time)
    assert f_pole == pytest.approx(m.phase_crossover_hz, rel=1e-6)


# ------------------------------------------------------------------------ (c) intersample
def test_intersample_response_matches_modified_z_transform():
    ps = load_plant_set("nss-v1-nominal")
    timing = ps.timing
    Ts = timing.sample_time
    plant = ps[0].with_loop_gain(1.1)
    pid = _pid(Ts)
    g = 4  # t = 0, Ts/4 (< Td = 0.264 Ts), Ts/2, 3 Ts/4
    f = np.geomspace(10.0, 0.5 / Ts * 0.999, 200)
    z = np.exp(2j * np.pi * f * Ts)
    a = analyse_case(plant, pid, timing, grid_points=g, f_plot=f)
    Ad, Bd, C0 = _delayed_zoh(plant, Ts)
    K = control.tf(list(NSS_DEMO_PID_NUM), list(NSS_DEMO_PID_DEN), Ts)
    P0 = control.ss(Ad, Bd, C0, 0, Ts)
    S = 1 / (1 + P0(z) * K(z))
    for i in range(g):
        Ct, Dt = _output_at(plant, Ts, i * Ts / g)
        Pt = control.ss(Ad, Bd, Ct, Dt, Ts)
        ref = 1 - Pt(z) * K(z) * S  # p_i = y(k Ts + t_i) + r[k], u = -K S r
        assert np.max(np.abs(a.position[i] - ref) / np.abs(ref)) < 1e-8, i


def test_bandwidths_and_peak_follow_their_definitions(nss_v1, demo_controller):
    L = loop_transfer(nss_v1[0], demo_controller, nss_v1.timing)
    m = stability_margins(L)
    f = frequency_grid(L.sample_time)
    S = np.abs(1 / (1 + L.siso(f)))
    T = np.abs(L.siso(f) / (1 + L.siso(f)))
    s_bw = abs(1 / (1 + L.siso([m.bandwidth_hz])[0]))
    t_bw = abs(L.siso([m.bandwidth_t_hz])[0] / (1 + L.siso([m.bandwidth_t_hz])[0]))
    assert s_bw == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    assert t_bw == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    assert np.all(S[f < m.bandwidth_hz] < 1 / math.sqrt(2))
    assert np.all(T[f < m.bandwidth_t_hz] > 1 / math.sqrt(2))
    assert 20 * np.log10(S.max()) <= m.max_sensitivity_db + 1e-12
    assert m.crossover_hz == min(m.gain_crossovers_hz)
    assert abs(L.siso([m.crossover_hz])[0]) == pytest.approx(1.0, abs=1e-10)
    # demo PID + notches, nominal case: the figures quoted in the report
    assert (m.gain_margin_db, m.phase_margin_deg) == pytest.approx((5.1528, 55.906), abs=1e-3)


# ------------------------------------------------------------------------ (d) the PES spectrum
def test_sensitivity_predicts_the_simulated_pes_spectrum(nss_v1, demo_controller):
    """|S|^2 (sensor + flutter) + |PES/torque|^2 torque matches a 2^20-sample simulation.

    One-sided PSDs [track^2/Hz]: a white sequence of variance s^2 at Ts has 2 Ts s^2; each
    flutter mode is a unit white sequence through its exact ZOH discretisation; the torque is
    two white samples per Ts (sigma 1e-4 sqrt(2) A each) through the lifted PES/torque_j maps.
    Bands of 32 Welch bins (51.6 Hz) average the estimate to a ~0.1 dB standard deviation.
    """
    timing = nss_v1.timing
    Ts = timing.sample_time
    plant = nss_v1[0]
    spec = DisturbanceSpec(rro=SourceSettings(enabled=False))
    dist = generate(spec, timing, 2**20, [11])
    lp = close_loop(plant, demo_controller, timing, 1)
    res = simulate_loops([lp], dist.loop_inputs(), sample_time=Ts, keep_control=False)
    f, meas = welch_psd(res.pes[0, 0, 2000:], Ts)
    f, meas = f[1:], meas[1:]
    L = loop_transfer(plant, demo_controller, timing).siso(f)
    R = closed_loop_response(lp, Ts)(f)
    flutter = np.zeros(f.size)
    for mode in NSS_FLUTTER_MODES:
        w = 2 * np.pi * mode.f_hz
        num, den, _ = cont2discrete(([mode.amplitude * 2 * mode.zeta * w * w],
                                     [1, 2 * mode.zeta * w, w * w]), Ts, method="zoh")
        flutter += np.abs(freqz(np.ravel(num), den, worN=2 * np.pi * f * Ts)[1]) ** 2
    sigma_t = spec.torque_sigma_a * math.sqrt(timing.torque_per_sample)
    pred = 2 * Ts * (np.abs(1 / (1 + L)) ** 2 * (spec.sensor_sigma_track**2 + flutter)
                     + sigma_t**2 * (np.abs(R[0, 2]) ** 2 + np.abs(R[0, 3]) ** 2))
    idx = np.flatnonzero((f >= 100) & (f <= 10_000))
    nb = idx.size // 32
    sl = slice(idx[0], idx[0] + nb * 32)
    err_db = 10 * np.log10(meas[sl].reshape(nb, 32).mean(1) / pred[sl].reshape(nb, 32).mean(1))
    assert np.max(np.abs(err_db)) < 1.0
    assert abs(np.mean(err_db)) < 0.1


# ------------------------------------------------------------------------ run level
def _config(cases: str, sources=("torque", "sensor", "flutter", "rro"), revolutions=80):
    from hddbench.config import DisturbanceConfig, RroConfig, SourceConfig, load_experiment

    cfg = load_experiment(CONFIGS / "experiments" / "nss-v1-demo.yaml")
    cfg = cfg.with_simulation(revolutions=revolutions).with_cases(cases)
    on = {k: SourceConfig(enabled=k in sources) for k in ("torque", "sensor", "flutter")}
    dist = DisturbanceConfig(**on, rro=RroConfig(enabled="rro" in sources))
    return dataclasses.replace(cfg, disturbances=dist)


def test_per_source_spectra_are_the_nominal_case_with_that_source_alone():
    from hddbench.problems.nss_tf.run import run_experiment

    out = run_experiment(_config("1,0,2", sources=("flutter",)), keep_control=False)
    an = out.analysis
    assert an.nominal == 1 and an.labels[1] == "m01 k+0%"
    k = an.sources.index("flutter")
    np.testing.assert_allclose(an.psd_sources[k], an.psd_pes[1], rtol=1e-9)
    assert np.all(np.delete(an.psd_sources, k, axis=0) == 0.0)
    assert an.psd_frequency_hz[1] == pytest.approx(1 / (16384 * an.sample_time))


def test_run_analysis_metrics_and_roundtrip(tmp_path):
    from hddbench.problems.nss_tf.run import run_experiment

    out = run_experiment(_config("0,1,2"), keep_control=False)
    an, metrics = out.analysis, out.metrics
    for entry, case in zip(metrics["cases"], an.cases, strict=True):
        assert set(ANALYSIS_METRICS) <= set(entry)
        assert entry["gain_margin_db"] == pytest.approx(abs(case.margins.gain_margin_db))
        assert entry["phase_margin_deg"] == pytest.approx(abs(case.margins.phase_margin_deg))
    gms = [c["gain_margin_db"] for c in metrics["cases"]]
    assert metrics["summary"]["worst"]["gain_margin_db"] == min(gms)
    assert metrics["summary"]["mean"]["gain_margin_db"] == pytest.approx(np.mean(gms))
    sens = [c["max_sensitivity_db"] for c in metrics["cases"]]
    assert metrics["summary"]["worst"]["max_sensitivity_db"] == max(sens)
    assert metrics["units"]["phase_margin_deg"] == "deg"
    an.write(tmp_path)
    back = RunAnalysis.read(tmp_path)
    assert back.labels == an.labels and back.nominal == an.nominal
    # Stored compactly for plots: complex64 responses, P_i and PSDs of the nominal case only.
    for i, (a, b) in enumerate(zip(an.cases, back.cases, strict=True)):
        assert a.margins == b.margins
        np.testing.assert_allclose(a.open_loop, b.open_loop, rtol=1e-6)
        if i == an.nominal:
            np.testing.assert_allclose(a.position, b.position, rtol=1e-6)
        else:
            assert b.position.shape == (0, a.frequency_hz.size)
    nom = an.nominal
    np.testing.assert_allclose(back.psd_pes[nom], an.psd_pes[nom], rtol=1e-6)
    np.testing.assert_allclose(back.psd_nrpe[nom], an.psd_nrpe[nom], rtol=1e-6)
    assert np.all(np.isnan(np.delete(back.psd_pes, nom, axis=0)))
    np.testing.assert_array_equal(back.psd_sources, an.psd_sources)


def test_unstable_case_gets_no_loop_figures(nss_v1):
    """PID without the notch stage: stable on Pn, unstable on the resonant model."""
    from hddbench.problems.nss_tf.run import run_experiment

    Ts = nss_v1.timing.sample_time
    plants = dataclasses.replace(nss_v1, plants=(nss_v1.nominal, nss_v1[0]))
    cfg = dataclasses.replace(_config("0"), plants=plants)
    out = run_experiment(cfg, controller=_pid(Ts), keep_control=False)
    good, bad = out.metrics["cases"]
    assert good["stable"] and not bad["stable"]
    assert all(bad[k] is None for k in ANALYSIS_METRICS)
    assert all(good[k] is not None for k in ANALYSIS_METRICS)
    assert out.metrics["summary"]["worst"]["gain_margin_db"] == good["gain_margin_db"]
    assert out.analysis.cases[1].margins.phase_margins_deg  # still computed, kept in the file
    assert np.all(np.isnan(out.analysis.psd_pes[1]))


def test_hold_impulse_response_is_the_controller_pulse_response(demo_controller):
    h = hold_impulse_response(demo_controller, periods=8)
    Ts = demo_controller.sample_time
    pulse = np.zeros(8)
    pulse[0] = 1.0
    ref = control.forced_response(demo_controller.lifted(), T=np.arange(8) * Ts, U=pulse).outputs
    np.testing.assert_allclose(h, np.asarray(ref).T, rtol=1e-12, atol=1e-15)
