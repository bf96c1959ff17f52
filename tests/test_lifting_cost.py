"""Lifted intersample cost (SDHINF.md section 1) against a direct ODE integration."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hddbench.core.lifting import (
    SampledDataPlant,
    hold_selection,
    lift_sampled_data,
    lifted_cost,
    merge_boundaries,
    uniform_boundaries,
)


def _random_plant(
    rng: np.random.Generator, n: int, nw: int, p: int, delay: float
) -> SampledDataPlant:
    M = rng.standard_normal((n, n))
    A = M - (np.max(np.linalg.eigvals(M).real) + 0.5) * np.eye(n)
    A *= 800.0  # rad/s: dynamics comparable with Ts = 1 ms
    return SampledDataPlant(
        A=A,
        B1=rng.standard_normal((n, nw)) * 500.0,
        B2=rng.standard_normal((n, 1)) * 500.0,
        C1=rng.standard_normal((p, n)),
        D11=rng.standard_normal((p, nw)),
        D12=rng.standard_normal((p, 1)),
        C2=rng.standard_normal((1, n)),
        delay=delay,
    )


def _ode_cost(plant, Ts, wb, hb, x0, u_before, w_vals, u_vals):
    """``int |z|^2 dt / Ts`` by solve_ivp, piece by piece between input breakpoints."""
    K = u_vals.shape[0]
    n, nw = plant.B1.shape
    Td = plant.delay
    hb_t = np.asarray(hb) * Ts
    wb_t = np.asarray(wb) * Ts

    def u_at(t: float) -> float:
        k, frac = divmod(t, Ts)
        k = int(k)
        seg = min(int(np.searchsorted(hb_t, frac, side="right") - 1), len(hb) - 2)
        return float(u_before[seg] if k < 0 else u_vals[k, seg])

    def w_at(t: float) -> np.ndarray:
        k, frac = divmod(t, Ts)
        c = min(int(np.searchsorted(wb_t, frac, side="right") - 1), len(wb) - 2)
        return w_vals[int(k), c * nw : (c + 1) * nw]

    pts = set()
    for k in range(-1, K):
        pts.update(k * Ts + wb_t)
        pts.update(k * Ts + hb_t)
        pts.update(k * Ts + hb_t + Td)
    pts = np.array(sorted(p for p in pts if 0.0 <= p <= K * Ts))
    y = np.concatenate([x0, [0.0]])
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        if b - a < 1e-15:
            continue
        m = 0.5 * (a + b)
        ud, un, w = u_at(m - Td), u_at(m), w_at(m)

        def f(t, s, ud=ud, un=un, w=w):
            x = s[:n]
            uz = ud if plant.cost_sees_delay else un
            z = plant.C1 @ x + plant.D11 @ w + plant.D12[:, 0] * uz
            return np.concatenate([plant.A @ x + plant.B1 @ w + plant.B2[:, 0] * ud, [z @ z]])

        sol = solve_ivp(f, (a, b), y, method="DOP853", rtol=1e-13, atol=1e-15)
        y = sol.y[:, -1]
    return y[-1] / Ts


@pytest.mark.parametrize(("delay_frac", "cost_sees_delay"), [(0.0, False), (0.37, False),
                                                             (0.37, True)])
def test_lifted_cost_equals_ode_integral(delay_frac: float, cost_sees_delay: bool) -> None:
    """Also with the penalty on the delayed input (a computation delay before the hold)."""
    rng = np.random.default_rng(5)
    Ts = 1e-3
    plant = _random_plant(rng, n=3, nw=2, p=2, delay=delay_frac * Ts)
    plant = replace(plant, cost_sees_delay=cost_sees_delay)
    wb = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, 4)), [1.0]])  # 5 non-uniform w cells
    hb = np.array([0.0, 0.55, 0.8, 1.0])  # non-uniform hold, r = 3
    lifted = lift_sampled_data(plant, Ts, wb, hb)
    K = 3
    x0 = rng.standard_normal(3)
    u_before = rng.standard_normal(3)
    w_vals = rng.standard_normal((K, 2 * 5))
    u_vals = rng.standard_normal((K, 3))
    W = w_vals * np.repeat(np.sqrt(np.diff(wb)), 2)[None, :]
    got = lifted_cost(lifted, x0, u_before, W, u_vals)
    want = _ode_cost(plant, Ts, wb, hb, x0, u_before, w_vals, u_vals)
    assert got == pytest.approx(want, rel=1e-8)
    assert lifted.spill == ((1, 2) if delay_frac else ())


def test_hold_selection_maps_cells_to_segments() -> None:
    cells = merge_boundaries(uniform_boundaries(8), [0.0, 0.74, 0.9, 0.95, 1.0])
    S = hold_selection(cells, [0.0, 0.74, 0.9, 0.95, 1.0])
    assert S.shape == (11, 4)
    np.testing.assert_array_equal(S.sum(axis=1), 1.0)
    np.testing.assert_array_equal(S.argmax(axis=1), [0, 0, 0, 0, 0, 0, 1, 1, 1, 2, 3])
    with pytest.raises(ValueError, match="not a cell boundary"):
        hold_selection(uniform_boundaries(8), [0.0, 0.74, 1.0])
