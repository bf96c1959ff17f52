"""The batched simulator against independent, straightforward references written here.

References: (a) python-control ``forced_response`` on the sampled closed loop; (b) a per-sample
loop at Tu = Ts/2 with scipy's ZOH discretisation and the Astrom-Wittenmark formula for a
fractional input delay; (c) a non-uniform hold integrated by ``solve_ivp`` (DOP853) between
breakpoints.  All on the same disturbance sequences; agreement to 1e-9 relative.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete

from hddbench.controllers.baseline import (
    NSS_DEMO_PID_DEN,
    NSS_DEMO_PID_NUM,
    benchmark_notch_stage,
)
from hddbench.core.controller import Controller, HoldSchedule
from hddbench.core.loop import close_loop
from hddbench.core.simulate import simulate_loops
from hddbench.problems.nss_common.disturbances import DisturbanceSpec, SourceSettings, generate

N_PERIODS = 600


def _rel_err(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def _c2d(A, B, h):
    Ad, Bd, *_ = cont2discrete((A, B, np.zeros((1, A.shape[0])), np.zeros((1, 1))), h, method="zoh")
    return Ad, Bd


def _simulate(plant, ctrl, timing, dist, engine="blocked", grid=1):
    lp = close_loop(plant, ctrl, timing, grid)
    return simulate_loops([lp], dist.loop_inputs(), sample_time=timing.sample_time, engine=engine)


@pytest.fixture(scope="module")
def disturbances(nss_v1):
    return generate(DisturbanceSpec(), nss_v1.timing, N_PERIODS, [7])


def test_single_rate_no_delay_matches_control_forced_response(nss_v1):
    timing = nss_v1.timing
    Ts = timing.sample_time
    plant = dataclasses.replace(nss_v1.nominal.with_loop_gain(1.1), delay=0.0)
    ctrl = Controller.from_transfer_function(NSS_DEMO_PID_NUM, NSS_DEMO_PID_DEN, Ts)
    spec = DisturbanceSpec(torque=SourceSettings(enabled=False))
    dist = generate(spec, timing, N_PERIODS, [3])
    res = _simulate(plant, ctrl, timing, dist)
    # python-control: sampled plant, controller, output disturbance n = sensor + flutter + rro
    P = control.c2d(control.ss(plant.A, plant.B * plant.loop_gain, plant.C, 0), Ts, "zoh")
    K = control.tf(list(NSS_DEMO_PID_NUM), list(NSS_DEMO_PID_DEN), Ts)
    S = control.feedback(1, P * K)  # PES = S n  (e = -PES)
    n = dist.sensor[0] + dist.flutter[0] + dist.rro[0]
    ref = control.forced_response(S, T=np.arange(N_PERIODS) * Ts, U=n).outputs
    assert _rel_err(res.pes[0, 0], ref) < 1e-9


@pytest.mark.parametrize("with_delay", [False, True])
@pytest.mark.parametrize("with_notch", [False, True])
def test_half_rate_reference_loop(nss_v1, disturbances, with_delay, with_notch):
    """Per-half-sample reference: PID at Ts, optional notch stage at Ts/2, torque at Ts/2."""
    timing = nss_v1.timing
    Ts = timing.sample_time
    h = Ts / 2
    # the PID alone destabilises the resonances: use Pn without the notch stage
    base = nss_v1[11] if with_notch else nss_v1.nominal.with_loop_gain(0.9)
    plant = base if with_delay else dataclasses.replace(base, delay=0.0)
    pid = Controller.from_transfer_function(NSS_DEMO_PID_NUM, NSS_DEMO_PID_DEN, Ts)
    notch = benchmark_notch_stage()
    ctrl = pid.followed_by(*notch, rate_multiple=2) if with_notch else pid
    res = _simulate(plant, ctrl, timing, disturbances, grid=2)
    assert res.stable[0]

    A, B, C = plant.A, plant.B * plant.loop_gain, plant.C
    tau = plant.delay
    assert tau < h
    Phi, G0 = _c2d(A, B, h - tau) if tau else _c2d(A, B, h)
    if tau:
        Phi_a, G_a = _c2d(A, B, h - tau)
        Phi_b, G_b = _c2d(A, B, tau)
        Phi, _ = _c2d(A, B, h)
        G0, G1 = G_a, Phi_a @ G_b
    else:
        G1 = np.zeros_like(G0)
    A1, B1, C1, D1 = pid.A, pid.B, pid.C, pid.D
    An, Bn, Cn, Dn = notch
    x = np.zeros((A.shape[0], 1))
    xc = np.zeros((A1.shape[0], 1))
    xn = np.zeros((An.shape[0], 1))
    u_prev = 0.0
    pes = np.zeros(N_PERIODS)
    pos_mid = np.zeros(N_PERIODS)
    d = disturbances
    for j in range(2 * N_PERIODS):
        k, half = divmod(j, 2)
        if half == 0:
            pes[k] = (C @ x)[0, 0] + d.sensor[0, k] + d.flutter[0, k] + d.rro[0, k]
            e = -pes[k]
            v1 = (C1 @ xc + D1 * e)[0, 0]
            xc = A1 @ xc + B1 * e
        else:
            pos_mid[k] = (C @ x)[0, 0] + d.flutter[0, k] + d.rro[0, k]
        if with_notch:
            out = (Cn @ xn + Dn * v1)[0, 0]
            xn = An @ xn + Bn * v1
        else:
            out = v1
        u = out + d.torque[0, k, half]
        x = Phi @ x + G0 * u + G1 * u_prev
        u_prev = u
    assert _rel_err(res.pes[0, 0], pes) < 1e-9
    # the intersample grid point at Ts/2 is the head position error there
    lp = close_loop(plant, ctrl, timing, 2)
    res2 = simulate_loops([lp], d.loop_inputs(), sample_time=Ts, keep_position=True)
    assert _rel_err(res2.position[0, 0, :, 1], pos_mid) < 1e-9
    # the per-period engine agrees with the blocked fast path
    res3 = _simulate(plant, ctrl, timing, disturbances, engine="periodic")
    assert _rel_err(res3.pes[0, 0], res.pes[0, 0]) < 1e-12


def test_nonuniform_hold_against_ode_integration(nss_v1):
    """0.74/0.16/0.05/0.05 Ts hold with the 10 us delay and torque at Ts/2, vs DOP853."""
    timing = nss_v1.timing
    Ts = timing.sample_time
    n_periods = 40
    plant = nss_v1.nominal
    pid = Controller.from_transfer_function(NSS_DEMO_PID_NUM, NSS_DEMO_PID_DEN, Ts)
    weights = np.array([[1.0], [0.8], [1.3], [0.6]])
    segs = (0.74, 0.16, 0.05, 0.05)
    ctrl = Controller(pid.A, pid.B, weights @ pid.C, weights @ pid.D, Ts, HoldSchedule(segs))
    dist = generate(DisturbanceSpec(), timing, n_periods, [11])
    res = _simulate(plant, ctrl, timing, dist)

    A, B, C = plant.A, plant.B * plant.loop_gain, plant.C
    Td = plant.delay
    hold_b = np.concatenate([[0.0], np.cumsum(segs)])
    u_hist: dict[int, np.ndarray] = {}

    def v(t):  # undelayed plant input at time t [s]
        if t < 0:
            return 0.0
        k = int(np.floor(t / Ts))
        f = t / Ts - k
        i = min(int(np.searchsorted(hold_b, f, side="right") - 1), 3)
        return u_hist[k][i] + dist.torque[0, k, int(f >= 0.5)]

    x = np.zeros(A.shape[0])
    pes = np.zeros(n_periods)
    for k in range(n_periods):
        pes[k] = C[0] @ x + dist.sensor[0, k] + dist.flutter[0, k] + dist.rro[0, k]
        u_hist[k] = _controller_outputs(ctrl, pes[: k + 1])
        t0 = k * Ts
        cuts = {t0, t0 + Ts}
        for kk in (k - 1, k):
            for b in list(hold_b) + [0.5]:
                t = (kk + b) * Ts + Td
                if t0 < t < t0 + Ts:
                    cuts.add(t)
        cuts_s = sorted(cuts)
        for a, b in zip(cuts_s[:-1], cuts_s[1:]):
            val = v(0.5 * (a + b) - Td)
            sol = solve_ivp(
                lambda t, z, val=val: A @ z + B[:, 0] * val,
                (a, b),
                x,
                method="DOP853",
                rtol=1e-13,
                atol=1e-18,
            )
            x = sol.y[:, -1]
    assert _rel_err(res.pes[0, 0], pes) < 1e-9


def _controller_outputs(ctrl, pes_so_far):
    """Run the controller recursion from scratch over e = -PES (tiny, so no state is kept)."""
    xc = np.zeros(ctrl.order)
    for e in -pes_so_far[:-1]:
        xc = ctrl.A @ xc + ctrl.B[:, 0] * e
    return ctrl.C @ xc + ctrl.D[:, 0] * (-pes_so_far[-1])


def test_unstable_case_is_reported_not_simulated(nss_v1, demo_controller):
    ctrl = dataclasses.replace(demo_controller, C=demo_controller.C * 40, D=demo_controller.D * 40)
    loops = [close_loop(p, ctrl, nss_v1.timing, 2) for p in nss_v1[:3]]
    dist = generate(DisturbanceSpec(), nss_v1.timing, 300, [0])
    with np.errstate(all="raise"):
        res = simulate_loops(loops, dist.loop_inputs(), sample_time=nss_v1.timing.sample_time)
    assert not res.stable.any()
    assert (res.spectral_radius > 1).all()
    assert np.isnan(res.pes).all()


def test_batch_equals_single_case_runs(nss_v1, demo_controller, disturbances):
    loops = [close_loop(p, demo_controller, nss_v1.timing, 4) for p in nss_v1[:6]]
    w = disturbances.loop_inputs()
    Ts = nss_v1.timing.sample_time
    batch = simulate_loops(loops, w, sample_time=Ts, skip=100)
    for c in (0, 5):
        one = simulate_loops([loops[c]], w, sample_time=Ts, skip=100)
        np.testing.assert_array_equal(one.pes[0], batch.pes[c])
        np.testing.assert_array_equal(one.position_moments[0], batch.position_moments[c])


def _controllers_of_every_kind(nss_v1, demo_controller):
    """One controller of each kind in the repository (skips a kind whose designer is absent)."""
    from hddbench.config import load_controller_file
    from hddbench.problems.nss_tf.run import design_controller

    # the demo's two half-period rows on a non-uniform 3-segment schedule (0.5, 0.3, 0.2) Ts
    d = demo_controller
    rows = [0, 1, 1]
    nonuniform = d.with_hold(
        d.C[rows], d.D[rows] * [[1.0], [1.0], [0.9]], HoldSchedule((0.5, 0.3, 0.2))
    )
    out = {"discrete (demo, Ts/2 notches)": demo_controller, "discrete non-uniform": nonuniform}
    configs = Path(__file__).resolve().parents[1] / "configs" / "controllers"
    for path in sorted(configs.glob("*.yaml")):
        spec = load_controller_file(path)
        ctrl = design_controller(spec, nss_v1) if spec.design_plant in (None, "nss-v1") else None
        if ctrl is not None:
            out[path.stem] = ctrl
    return out


def test_fast_path_equals_exact_engine_for_every_controller_kind(nss_v1, demo_controller):
    dist = generate(DisturbanceSpec(), nss_v1.timing, 2000, [5])
    Ts = nss_v1.timing.sample_time
    ctrls = _controllers_of_every_kind(nss_v1, demo_controller)
    assert {"nss-demo-pid-notch", "cra-pid-k1.25"} <= set(ctrls)
    for name, ctrl in ctrls.items():
        loops = [close_loop(p, ctrl, nss_v1.timing, 8) for p in nss_v1[:3]]
        fast = simulate_loops(loops, dist.loop_inputs(), sample_time=Ts, skip=264)
        ref = simulate_loops(loops, dist.loop_inputs(), sample_time=Ts, skip=264, engine="periodic")
        assert fast.stable.all(), name
        assert _rel_err(fast.pes, ref.pes) < 1e-9, name
        assert _rel_err(fast.control, ref.control) < 1e-9, name
        np.testing.assert_allclose(fast.position_moments, ref.position_moments, rtol=1e-9)


def test_figures_do_not_depend_on_batch_or_worker_grouping(nss_v1, demo_controller):
    """A case's bits are the same alone, in a batch of 30 and split over 2 workers."""
    loops = [close_loop(p, demo_controller, nss_v1.timing, 8) for p in nss_v1]
    w = generate(DisturbanceSpec(), nss_v1.timing, 3000, [1]).loop_inputs()
    Ts = nss_v1.timing.sample_time
    full = simulate_loops(loops, w, sample_time=Ts, skip=264, workers=2)
    part = simulate_loops(loops[4:11], w, sample_time=Ts, skip=264, workers=1, keep_control=False)
    for i, c in enumerate(range(4, 11)):
        np.testing.assert_array_equal(part.pes[i], full.pes[c])
        np.testing.assert_array_equal(part.position_moments[i], full.position_moments[c])
