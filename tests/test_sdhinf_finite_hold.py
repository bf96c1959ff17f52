"""The finite-dimensional generalized hold H(t) = Cc e^{Dc t} Bc (Ohno & Hara eq. (7)).

The parametrisation is checked against an independent pointwise evaluation of Cc e^{Dc t} Bc
(scipy.linalg.expm at Gauss-Legendre nodes of each cell); the synthesis over it against two
known answers: order 1 of the polynomial basis is the zero-order hold, so its gamma_opt is the
direct single-rate design's; the LQ Hamiltonian basis holds the optimal generalized hold's
structure (Kabamba; Sun, Nagpal and Khargonekar), so its gamma_opt is the free GHF's.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.linalg import expm

from hddbench.controllers.sdhinf import SdhinfConfig, build_generalised_plant, design
from hddbench.controllers.sdhinf.finite_hold import (
    FiniteHold,
    _split_stable,
    finite_hold,
    hamiltonian_hold,
    polynomial_hold,
)
from hddbench.core.lifting import uniform_boundaries
from hddbench.errors import DesignError
from hddbench.problems.nss_common.plants import load_plant_set

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(12)


def _cell_average_by_expm(hold_value, a: float, b: float) -> np.ndarray:
    """(1/(b-a)) int_a^b hold_value(t) dt by 12-point Gauss-Legendre (independent of the code)."""
    t = 0.5 * (b - a) * _NODES + 0.5 * (a + b)
    return sum(w * hold_value(tk) for w, tk in zip(_WEIGHTS, t, strict=True)) / 2.0


@pytest.fixture(scope="module")
def di():
    return load_plant_set("double-integrator")


@pytest.fixture(scope="module")
def paper_gp(di):
    cfg = SdhinfConfig(uncertainty_channel="plant-input", effort=0.01, eps=30.0)
    Ts = di.timing.sample_time
    return build_generalised_plant(cfg.weights(Ts), di.nominal, Ts), Ts


def test_cell_averages_match_pointwise_expm_for_a_matrix_hold() -> None:
    rng = np.random.default_rng(3)
    Dc = rng.standard_normal((4, 4)) * 3.0
    Cc = rng.standard_normal((1, 4))
    hold = FiniteHold(Dc, Cc, np.eye(4))
    cells = np.array([0.0, 0.1, 0.35, 0.74, 0.9, 1.0])
    S = hold.cell_averages(cells)
    for i, (a, b) in enumerate(zip(cells[:-1], cells[1:], strict=True)):
        ref = _cell_average_by_expm(lambda t: Cc @ expm(Dc * t), a, b)
        np.testing.assert_allclose(S[i], ref[0], rtol=1e-10, atol=1e-12)


def test_polynomial_basis_spans_the_polynomials_orthonormally() -> None:
    hold = polynomial_hold(3)
    assert hold.order == 3 and hold.outputs == 3
    cells = uniform_boundaries(64)
    S = hold.cell_averages(cells)
    # cell averages of 1, t, t^2 / 2 lie in the span: least squares leaves nothing
    mid, tau = 0.5 * (cells[1:] + cells[:-1]), np.diff(cells)
    mono = np.stack([np.ones(64), mid, (mid**2 + tau**2 / 12) / 2], -1)
    coef, *_ = np.linalg.lstsq(S, mono, rcond=None)
    np.testing.assert_allclose(S @ coef, mono, atol=1e-12)
    # L2-orthonormal on [0, 1) (to the Gram's cell resolution)
    fine = hold.cell_averages(uniform_boundaries(128))
    np.testing.assert_allclose(fine.T @ fine / 128, np.eye(3), atol=1e-3)  # O(1/N^2) Gram


def test_hamiltonian_basis_is_the_lq_hamiltonian_split_at_t1(paper_gp) -> None:
    """Dc = T^-1 ham T = blockdiag(forward, antistable), Cc = c0 T; the cell averages equal the
    pointwise Cc_f e^{D_f t} Bc_f + Cc_r e^{D_r (t - 1)} Bc_r (expm at Gauss nodes)."""
    gp, Ts = paper_gp
    A, B2, C1, D12 = gp.A * Ts, gp.B2 * Ts, gp.C1, gp.D12
    R = float((D12.T @ D12)[0, 0])
    Ar = A - B2 @ (D12.T @ C1) / R
    Q = C1.T @ (np.eye(C1.shape[0]) - D12 @ D12.T / R) @ C1
    ham = np.block([[Ar, -B2 @ B2.T / R], [-Q, -Ar.T]])
    c0 = -np.hstack([D12.T @ C1, B2.T]) / R
    Db, T, nf = _split_stable(ham)
    np.testing.assert_allclose(ham @ T, T @ Db, atol=1e-9 * np.abs(ham).max() * np.abs(T).max())
    # the modes growing faster than e^t per period are anchored at t = 1 (here +6.3, +252)
    assert np.all(np.linalg.eigvals(Db[:nf, :nf]).real <= 1.0)
    assert np.all(np.linalg.eigvals(Db[nf:, nf:]).real > 1.0)
    ev = np.linalg.eigvals(ham)  # a Hamiltonian's spectrum is symmetric about the axis
    assert np.sum(ev.real > 1.0) == np.sum(ev.real < -1.0) == ham.shape[0] - nf == 2
    hold = hamiltonian_hold(gp, Ts, None)
    assert hold.order == 2 * gp.order and hold.reverse == ham.shape[0] - nf
    np.testing.assert_allclose(hold.Dc, Db)
    np.testing.assert_allclose(hold.Cc, c0 @ T)
    f, Df, Dr = nf, Db[:nf, :nf], Db[nf:, nf:]

    def value(t: float) -> np.ndarray:
        return (hold.Cc[:, :f] @ expm(Df * t) @ hold.Bc[:f]
                + hold.Cc[:, f:] @ expm(Dr * (t - 1.0)) @ hold.Bc[f:])

    cells = uniform_boundaries(32)
    S = hold.cell_averages(cells)
    for i, (a, b) in enumerate(zip(cells[:-1], cells[1:], strict=True)):
        ref = _cell_average_by_expm(value, a, b)
        # 1e-6 is the conditioning of the orthonormal combination of e^{+-252 t} modes
        np.testing.assert_allclose(S[i], ref[0], rtol=1e-5, atol=1e-8 * np.abs(S).max())


def test_config_of_the_hold_basis() -> None:
    cfg = SdhinfConfig(hold_basis={"kind": "polynomial", "order": 2})
    assert cfg.hold_basis is not None and cfg.hold_basis.order == 2
    assert "hold_basis" not in SdhinfConfig().model_dump(mode="json")  # hashes unchanged
    with pytest.raises(ValidationError, match="needs its order"):
        SdhinfConfig(hold_basis={"kind": "polynomial"})
    with pytest.raises(ValidationError, match="needs dc"):
        SdhinfConfig(hold_basis={"kind": "matrix", "dc": [[0.0]]})
    with pytest.raises(ValidationError, match="belong to a matrix"):
        SdhinfConfig(hold_basis={"kind": "adjoint", "cc": [1.0]})
    with pytest.raises(DesignError, match="square"):
        finite_hold("matrix", None, None, 1.0, [[0.0, 1.0]], [1.0])  # type: ignore[arg-type]


def test_order_one_polynomial_hold_is_the_single_rate_design(di) -> None:
    base = {"uncertainty_channel": "plant-input", "effort": 0.01, "eps": 30.0,
            "implementation": "single-rate", "gamma_rtol": 1e-5}
    free = design(SdhinfConfig(**base), di)
    zoh = design(SdhinfConfig(**base, table=False,
                              hold_basis={"kind": "polynomial", "order": 1}), di)
    direct = free.info["implementations"]["single-rate"]["direct_design_gamma"]
    assert zoh.info["gamma_opt"] == pytest.approx(direct, rel=2e-4)
    assert zoh.info["hold_basis"]["outputs"] == 1
    H = np.asarray(zoh.info["hold_function"])
    np.testing.assert_allclose(H, np.broadcast_to(H[0], H.shape), atol=1e-12 * np.abs(H).max())
    # the free GHF does better than any fixed hold
    assert free.info["gamma_opt"] < 0.9 * zoh.info["gamma_opt"]


def test_hamiltonian_hold_reaches_the_free_ghf_gamma(di) -> None:
    base = {"uncertainty_channel": "plant-input", "effort": 0.01, "eps": 30.0, "table": False,
            "implementation": "ghf"}
    free = design(SdhinfConfig(**base), di)
    ham = design(SdhinfConfig(**base, hold_basis={"kind": "hamiltonian"}), di)
    poly = design(SdhinfConfig(**base, hold_basis={"kind": "polynomial", "order": 2}), di)
    assert ham.info["gamma_opt"] == pytest.approx(free.info["gamma_opt"], rel=1e-3)
    assert poly.info["gamma_opt"] > 1.05 * free.info["gamma_opt"]
