"""Many actuators through the one loop construction (loop.py): a dual-stage plant and controller.

- With the second actuator's path switched off, the dual-stage loop is the single-actuator
  loop of the first actuator alone (same disturbances, round-off agreement).
- The open loop broken at the sampler is the sum of the paths (linearity).
- A dual-stage loop with both paths active against a per-step reference written here:
  exact ZOH of each actuator on its own at the union of the hold boundaries.
- Bad input: an actuator the plant lacks, a wrong number of controller outputs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import block_diag
from scipy.signal import cont2discrete

from hddbench.core.analysis import loop_transfer
from hddbench.core.controller import Controller, HoldSchedule
from hddbench.core.loop import close_loop
from hddbench.core.simulate import simulate_loops
from hddbench.errors import ConfigError
from hddbench.problems.nss_common.disturbances import DisturbanceSpec, generate
from hddbench.problems.nss_common.plants import Plant

N_PERIODS = 400
PZT_HZ, PZT_ZETA = 21000.0, 0.05


def _pzt_model():
    w = 2 * np.pi * PZT_HZ
    A = np.array([[0.0, 1.0], [-w * w, -2 * PZT_ZETA * w]])
    B = np.array([[0.0], [w * w]])  # unit DC gain [track / unit input]
    C = np.array([[1.0, 0.0]])
    return A, B, C


def _dual(vcm: Plant, pzt_delay: float | None = None) -> Plant:
    Ap, Bp, Cp = _pzt_model()
    A = block_diag(vcm.A, Ap)
    B = block_diag(vcm.B, Bp)
    C = np.hstack([vcm.C, Cp])
    mon = np.hstack([np.zeros_like(vcm.C), Cp])
    delays = None if pzt_delay is None else (vcm.delay, pzt_delay)
    return Plant(A, B, C, vcm.delay, vcm.loop_gain, "dual", 1, {}, ("vcm", "pzt"), delays,
                 ("ycp",), mon)


def _pzt_controller(Ts: float, on: bool) -> Controller:
    # a lead-lag at Ts followed by nothing, held on 3 equal segments (boundaries 1/3, 2/3 that
    # the VCM's Ts/2 notch stage does not have: the union has 4 input segments)
    A = np.array([[0.6, 0.1], [0.0, 0.3]])
    B = np.array([[1.0], [0.5]])
    k = 1.0 if on else 0.0
    C = k * np.array([[0.2, -0.1], [0.15, -0.05], [0.1, 0.02]])
    D = k * np.array([[0.3], [0.25], [0.2]])
    return Controller(A, B, C, D, Ts, HoldSchedule.uniform(3), "pzt", actuators=("pzt",))


@pytest.fixture(scope="module")
def setting(nss_v1, demo_controller):
    timing = nss_v1.timing
    vcm = nss_v1[0]
    dist = generate(DisturbanceSpec(), timing, N_PERIODS, [5])
    return timing, vcm, demo_controller, dist


def test_pzt_path_off_equals_single_actuator_loop(setting):
    timing, vcm, ctrl, dist = setting
    Ts = timing.sample_time
    dual = _dual(vcm, pzt_delay=3e-6)
    both = Controller.stack([ctrl, _pzt_controller(Ts, on=False)], ("vcm", "pzt"))
    w = dist.loop_inputs()
    one = simulate_loops([close_loop(vcm, ctrl, timing, 8)], w, sample_time=Ts,
                         keep_position=True)
    two = simulate_loops([close_loop(dual, both, timing, 8)], w, sample_time=Ts,
                         keep_position=True, keep_monitor=True)
    scale = np.max(np.abs(one.pes))
    assert np.max(np.abs(two.pes - one.pes)) < 1e-9 * scale
    assert np.max(np.abs(two.position - one.position)) < 1e-9 * scale
    vcm_rows = both.rows_of("vcm")
    assert np.max(np.abs(two.control[..., vcm_rows] - one.control)) < 1e-9 * np.max(
        np.abs(one.control))
    assert np.all(two.control[..., both.rows_of("pzt")] == 0.0)
    assert two.monitors == ("ycp",)
    assert np.max(np.abs(two.monitor)) == 0.0  # PZT never driven: its stroke stays 0


def test_open_loop_is_the_sum_of_the_paths(setting):
    timing, vcm, ctrl, _ = setting
    Ts = timing.sample_time
    dual = _dual(vcm)
    both = Controller.stack([ctrl, _pzt_controller(Ts, on=True)], ("vcm", "pzt"))
    f = np.geomspace(10.0, 0.5 / Ts, 50)
    L = loop_transfer(dual, both, timing).siso(f)
    Lv = loop_transfer(dual, both, timing, "vcm").siso(f)
    Lp = loop_transfer(dual, both, timing, "pzt").siso(f)
    np.testing.assert_allclose(L, Lv + Lp, rtol=1e-9)
    np.testing.assert_allclose(Lv, loop_transfer(vcm, ctrl, timing).siso(f), rtol=1e-8)


def _per_step_reference(dual: Plant, both: Controller, timing, w, points: int):
    """Per-step loop at the union of hold boundaries and torque instants (exact ZOH each step).

    Written from loop.py's definitions (no delay here): at k Ts the PES is read, every
    controller output row is formed, and each input segment holds its actuator's row.
    """
    Ts = timing.sample_time
    n_seg = points
    h = Ts / n_seg
    Ad, Bd, *_ = cont2discrete((dual.A, dual.B, dual.C, np.zeros((1, 2))), h, method="zoh")
    T = timing.torque_per_sample
    xp = np.zeros(dual.order)
    xc = np.zeros(both.order)
    rv, rp = both.rows_of("vcm"), both.rows_of("pzt")
    hv, hp = both.holds
    pes = np.zeros(w.shape[0])
    pos = np.zeros((w.shape[0], n_seg))
    for k in range(w.shape[0]):
        s, r, tq = w[k, 0], w[k, 1], w[k, 2:]
        y = float((dual.C @ xp)[0])
        pes[k] = y + s + r
        e = -pes[k]
        u = both.C @ xc + both.D[:, 0] * e
        xc = both.A @ xc + both.B[:, 0] * e
        for j in range(n_seg):
            t = (j + 0.5) / n_seg
            iv = rv.start + int(np.searchsorted(hv.boundaries, t, side="right") - 1)
            ip = rp.start + int(np.searchsorted(hp.boundaries, t, side="right") - 1)
            v = np.array([u[iv] + tq[int(t * T)], u[ip]]) * dual.loop_gain
            pos[k, j] = float((dual.C @ xp)[0]) + r
            xp = Ad @ xp + Bd @ v
    return pes, pos


def test_dual_stage_loop_matches_per_step_reference(setting):
    timing, vcm, ctrl, dist = setting
    Ts = timing.sample_time
    vcm0 = dataclasses.replace(vcm, delay=0.0)
    dual = _dual(vcm0)
    both = Controller.stack([ctrl, _pzt_controller(Ts, on=True)], ("vcm", "pzt"))
    w = dist.loop_inputs()[:, :200]
    res = simulate_loops([close_loop(dual, both, timing, 6)], w, sample_time=Ts,
                         keep_position=True)
    pes, pos = _per_step_reference(dual, both, timing, w[0], 6)
    scale = np.max(np.abs(pes))
    assert np.max(np.abs(res.pes[0, 0] - pes)) < 1e-9 * scale
    assert np.max(np.abs(res.position[0, 0] - pos)) < 1e-9 * scale


def test_actuator_names_and_counts_are_checked(setting):
    timing, vcm, ctrl, _ = setting
    Ts = timing.sample_time
    dual = _dual(vcm)
    wrong = Controller.stack([ctrl, _pzt_controller(Ts, on=True)], ("vcm", "pzx"))
    with pytest.raises(ConfigError, match="actuator 'pzx' is not an input of plant 'dual'"):
        close_loop(dual, wrong, timing, 1)
    with pytest.raises(ConfigError, match="has 1 output.*has 2 input"):
        close_loop(dual, ctrl, timing, 1)
    with pytest.raises(ConfigError, match="2 input column"):
        Plant(dual.A, dual.B, dual.C, 0.0, inputs=("vcm",))
