"""Minimal realisation (hddbench.controllers.minimal) and its use in the SD-H-inf designer."""

from __future__ import annotations

import numpy as np
import pytest

from hddbench.controllers.minimal import MINREAL_TOL, minimal_realisation
from hddbench.controllers.sdhinf import SdhinfConfig, build_generalised_plant, design
from hddbench.controllers.sdhinf.design import lifted_problem, minimal_controller
from hddbench.controllers.sdhinf.synthesis import (
    LiftedController,
    closed_loop,
    discrete_hinf_norm,
    synthesise,
)
from hddbench.problems.nss_common.plants import load_plant_set


def _response(A, B, C, D, z):
    n = A.shape[0]
    return C @ np.linalg.solve(z * np.eye(n) - A, B) + D


def _hidden(coupling: float, seed: int = 0):
    """A 2-state system plus a third mode that reaches the output only through ``coupling``,
    in scrambled coordinates (so the staircase has to find it)."""
    rng = np.random.default_rng(seed)
    A = np.diag([0.5, 0.8, -0.3])
    B = np.array([[1.0], [1.0], [1.0]])
    C = np.array([[1.0, 1.0, coupling]])
    T = rng.standard_normal((3, 3))
    Ti = np.linalg.inv(T)
    return Ti @ A @ T, Ti @ B, C @ T, np.array([[0.2]])


def test_added_unobservable_mode_is_removed_with_the_same_response() -> None:
    A, B, C, D = _hidden(0.0)
    red = minimal_realisation(A, B, C, D)
    assert (red.order_before, red.order) == (3, 2)
    assert np.allclose(np.sort(np.linalg.eigvals(red.A).real), [0.5, 0.8], atol=1e-12)
    for z in np.exp(1j * np.linspace(0.0, np.pi, 7)):
        assert np.allclose(_response(red.A, red.B, red.C, red.D, z), _response(A, B, C, D, z),
                           rtol=1e-12, atol=1e-12)


def test_added_uncontrollable_mode_is_removed() -> None:
    A, B, C, D = _hidden(1.0)
    # transpose: the hidden mode is now unreachable from the input
    red = minimal_realisation(A.T, C.T, B.T, D.T)
    assert red.order == 3
    A = np.diag([0.5, 0.8, -0.3])
    red = minimal_realisation(A, np.array([[1.0], [1.0], [0.0]]), np.ones((1, 3)), np.zeros((1, 1)))
    assert red.order == 2


@pytest.mark.parametrize(("coupling", "order"), [(1e-14, 2), (1e-12, 2), (1e-9, 2), (1e-5, 3),
                                                 (1e-3, 3)])
@pytest.mark.parametrize("seed", range(5))
def test_tolerance_removes_round_off_couplings_and_keeps_small_real_ones(coupling, order,
                                                                        seed) -> None:
    assert MINREAL_TOL == 1e-7
    assert minimal_realisation(*_hidden(coupling, seed)).order == order


def test_stateless_system_and_bad_tolerance() -> None:
    red = minimal_realisation(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[2.0]])
    assert red.order == 0 and red.D[0, 0] == 2.0
    with pytest.raises(ValueError, match="tolerance"):
        minimal_realisation(*_hidden(0.0), tol=0.0)


@pytest.fixture(scope="module")
def di():
    return load_plant_set("double-integrator")


def test_lifted_controller_with_added_mode_is_reduced_and_loop_unchanged(di) -> None:
    """sb10dd's controller of the paper setting, plus a deliberately unobservable mode: the
    minimal realisation removes it and the delay spill; the closed-loop H-inf norm agrees."""
    cfg = SdhinfConfig(cells=16)
    Ts = di.timing.sample_time
    gp = build_generalised_plant(cfg.weights(Ts), di.nominal, Ts)
    problem = lifted_problem(gp, Ts, 16, tuple([1 / 16] * 16))
    K = synthesise(problem).controller
    n = K.order
    Ak = np.block([[K.Ak, np.zeros((n, 1))], [np.ones((1, n)) * 1e-2, np.array([[0.5]])]])
    padded = LiftedController(Ak, np.vstack([K.Bk, [[1.0]]]), np.hstack([K.Ck, np.zeros((16, 1))]),
                              K.Dk)
    Km = minimal_controller(padded, MINREAL_TOL)
    assert n == 7 + 4  # 7 plant/weight states, 4 spill cells (0.2 Ts of 16 cells, rounded up)
    assert Km.order == 7
    full = discrete_hinf_norm(*closed_loop(problem, padded), rtol=1e-10)
    reduced = discrete_hinf_norm(*closed_loop(problem, Km), rtol=1e-10)
    assert reduced == pytest.approx(full, rel=1e-6)


def test_designer_returns_the_minimal_controller(di) -> None:
    info = design(SdhinfConfig(cells=16, table=False, implementation="ghf"), di).info
    assert (info["controller_order_full"], info["controller_order"]) == (11, 7)
    assert info["minreal_tol"] == MINREAL_TOL
    # the achieved norm of the minimal GHF loop is the synthesis' one
    assert info["implementations"]["ghf"]["closed_loop_hinf"] == pytest.approx(
        info["gamma_achieved"], rel=1e-6)
