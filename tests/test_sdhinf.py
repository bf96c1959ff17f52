"""Sampled-data H-infinity designer (hddbench.controllers.sdhinf; SDHINF.md, Ohno & Hara)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from hddbench.controllers.sdhinf import (
    SdhinfConfig,
    bisect_gamma,
    build_generalised_plant,
    check_assumptions,
    design,
    lifted_problem,
    synthesise,
)
from hddbench.controllers.sdhinf.cayley import cayley_gamma_opt, cayley_to_continuous
from hddbench.controllers.sdhinf.synthesis import closed_loop, discrete_hinf_norm
from hddbench.core.loop import close_loop
from hddbench.errors import DesignError
from hddbench.problems.nss_common.plants import load_plant_set

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "controllers"


@pytest.fixture(scope="module")
def di():
    return load_plant_set("double-integrator")


@pytest.fixture(scope="module")
def paper_design(di):
    """The paper's setting (double integrator, 10 kHz), Nf = 32, SQP on sigma_max."""
    return design(SdhinfConfig(sqp_objective="sigma"), di)


def _problem(di, cells: int, **changes):
    cfg = SdhinfConfig()
    Ts = di.timing.sample_time
    weights = replace(cfg.weights(Ts), **changes)
    gp = build_generalised_plant(weights, di.nominal, Ts)
    return lifted_problem(gp, Ts, cells, tuple([1.0 / cells] * cells))


def test_cayley_map_preserves_the_frequency_response() -> None:
    rng = np.random.default_rng(1)
    A = 0.5 * rng.standard_normal((3, 3))
    B, C, D = rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), rng.standard_normal((2, 2))
    Ac, Bc, Cc, Dc = cayley_to_continuous(A, B, C, D)
    for s in (0.3j, 2.0j, 0.1 + 1.0j):
        z = (1 + s) / (1 - s)
        Gd = D + C @ np.linalg.solve(z * np.eye(3) - A, B)
        Gc = Dc + Cc @ np.linalg.solve(s * np.eye(3) - Ac, Bc)
        np.testing.assert_allclose(Gc, Gd, rtol=1e-10, atol=1e-12)


def test_sb10dd_bisection_agrees_with_cayley_route(di) -> None:
    problem = _problem(di, 4)
    checked = bisect_gamma(problem, rtol=1e-7).gamma_opt
    cayley = cayley_gamma_opt(problem)
    assert checked == pytest.approx(cayley, rel=1e-4)


def test_design_verifies_the_achieved_norm(di) -> None:
    problem = _problem(di, 8)
    res = synthesise(problem, gamma_factor=1.02)
    assert res.gamma_opt <= res.gamma_achieved <= res.gamma_design
    assert res.gamma_design == pytest.approx(1.02 * res.gamma_opt)
    assert discrete_hinf_norm(*closed_loop(problem, res.controller)) == pytest.approx(
        res.gamma_achieved, rel=1e-6
    )


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"eps": 0.0}, r"\(A1\) the lifted plant is not stabilisable.*servo integrator"),
        ({"sensor_noise": 0.0}, r"\(A2\) D21 does not have full row rank"),
    ],
)
def test_failed_assumption_is_named(di, changes, message) -> None:
    with pytest.raises(DesignError, match=message):
        check_assumptions(_problem(di, 4, **changes))


def test_rank_deficient_d12_is_named(di) -> None:
    # With eta = 0 the intersample cost still sees u (through the plant inside a cell), so
    # remove the control from z outright.
    problem = _problem(di, 4)
    problem = replace(problem, D12=np.zeros_like(problem.D12))
    with pytest.raises(DesignError, match=r"\(A2\) D12 does not have full column rank"):
        synthesise(problem)


def test_infeasible_gamma_range_is_reported(di) -> None:
    with pytest.raises(DesignError, match=r"no gamma up to 1 is achievable.*Riccati"):
        bisect_gamma(_problem(di, 4), gamma_start=0.5, gamma_max=1.0)


def test_gamma_opt_settles_as_cells_grow(di) -> None:
    gammas = [bisect_gamma(_problem(di, nf), rtol=1e-6).gamma_opt for nf in (8, 16, 32, 64)]
    steps = np.abs(np.diff(gammas))
    assert np.all(steps[1:] <= steps[:-1] + 1e-6 * gammas[-1])  # changes shrink
    assert steps[-1] <= 1e-3 * gammas[-1]  # settled to 3 digits by Nf = 32 -> 64
    assert np.all(np.diff(gammas) >= -1e-6 * gammas[-1])  # finer w only raises the bound


def test_implementation_table_of_the_paper_setting(paper_design) -> None:
    info = paper_design.info
    table = info["implementations"]
    assert set(table) == {"ghf", "uniform-2", "uniform-4", "nonuniform-4", "single-rate"}
    seg = table["nonuniform-4"]["segments"]
    assert sum(seg) == pytest.approx(1.0, abs=1e-9) and min(seg) >= 0.05 - 1e-9
    assert table["nonuniform-4"]["sigma_max_error"] < table["uniform-4"]["sigma_max_error"]
    assert table["uniform-4"]["sigma_max_error"] < table["uniform-2"]["sigma_max_error"]
    assert table["uniform-2"]["sigma_max_error"] < table["single-rate"]["sigma_max_error"]
    assert table["ghf"]["closed_loop_hinf"] == pytest.approx(info["gamma_achieved"])
    for row in table.values():
        assert row["closed_loop_stable"]
        # the GHF is the most free hold; a direct design beats the GHF-derived implementation
        assert info["gamma_opt"] <= row["direct_design_gamma"] * (1 + 1e-4)
        assert row["direct_design_gamma"] <= row["closed_loop_hinf"] * (1 + 1e-4)
    # minimal realisation: the 7 delay-spill states of the lifting (20 us = 6.4 of 32 cells)
    # cancel, leaving the 7 plant-and-weight states; H(t) spans 6 directions of xhat
    assert (info["controller_order_full"], info["controller_order"]) == (14, 7)
    assert np.asarray(info["hold_function"]).shape == (32, 6)
    json.dumps(info)


@pytest.mark.parametrize(("implementation", "direct"), [("ghf", False), ("uniform-4", True)])
def test_closed_loop_matches_the_simulator_lifting(di, implementation, direct) -> None:
    cfg = SdhinfConfig(cells=16, implementation=implementation, direct=direct, table=False)
    ctrl = design(cfg, di)
    assert ctrl.hold.count == (16 if implementation == "ghf" else 4)
    loop = close_loop(di.nominal, ctrl, di.timing, 1)
    assert loop.stable
    # design-side closed loop with the same controller (sb10dd sign: B, D negated)
    Ts = di.timing.sample_time
    gp = build_generalised_plant(cfg.weights(Ts), di.nominal, Ts)
    problem = lifted_problem(gp, Ts, 16, ctrl.hold.segments)
    from hddbench.controllers.sdhinf.synthesis import LiftedController

    K = LiftedController(ctrl.A, -ctrl.B, ctrl.C, -ctrl.D)
    design_poles = np.linalg.eigvals(closed_loop(problem, K)[0])
    for lam in np.linalg.eigvals(loop.F):
        if abs(lam) > 1e-6:
            assert np.min(np.abs(design_poles - lam)) < 1e-6 * max(1.0, abs(lam))


def test_config_rejects_typos_and_unknown_implementations() -> None:
    with pytest.raises(ValidationError, match="extra"):
        SdhinfConfig(gama_factor=1.1)
    with pytest.raises(ValidationError, match="unknown implementation"):
        SdhinfConfig(implementation="nonuniform")


@pytest.mark.parametrize("name", ["sdhinf-ohno-hara.yaml"])
def test_shipped_configs_validate(name) -> None:
    data = yaml.safe_load((CONFIGS / name).read_text())
    data.pop("plant", None)
    cfg = SdhinfConfig(**data)
    assert cfg.kind == "sdhinf" and math.isfinite(cfg.gamma_factor)


# ---------------------------------------------------------------------------------------------
# The nss-v1 design (configs/controllers/sdhinf-nss-v1*.yaml) and its design model
# ---------------------------------------------------------------------------------------------
NSS_CONFIGS = ["sdhinf-nss-v1.yaml"] + [
    f"sdhinf-nss-v1-{impl}.yaml"
    for impl in ("nonuniform-4", "uniform-4", "uniform-2", "single-rate")
]


@pytest.fixture(scope="module")
def nss_v1():
    return load_plant_set("nss-v1")


def _nss_config(**changes) -> SdhinfConfig:
    data = yaml.safe_load((CONFIGS / "sdhinf-nss-v1.yaml").read_text())
    assert data.pop("plant") == "nss-v1"
    return SdhinfConfig(**{**data, **changes})


def _modal_response(f_hz, fn_hz, zeta, gain, delay_s):
    """BENCHMARK.md: (Kf / m / Tp) sum_i gain_i / (s^2 + 2 zeta_i wn_i s + wn_i^2) e^{-s Td}."""
    s = 2j * np.pi * np.asarray(f_hz)
    kg_tp = 0.9512 / 1e-3 / 2.54e-7
    total = sum(
        g / (s**2 + 2 * z * (2 * np.pi * fn) * s + (2 * np.pi * fn) ** 2)
        for fn, z, g in zip(fn_hz, zeta, gain, strict=True)
    )
    return kg_tp * total * np.exp(-s * delay_s)


def test_design_model_is_the_benchmark_modal_sum(nss_v1) -> None:
    from hddbench.controllers.sdhinf import DesignModel, build_design_model

    f = np.array([50.0, 900.0, 3000.0, 4100.0, 7000.0, 12000.0])
    full = build_design_model(DesignModel(modes=[1, 2, 3, 4, 5, 6, 7]), nss_v1)
    np.testing.assert_allclose(
        full.frequency_response(f), nss_v1[0].frequency_response(f), rtol=1e-10
    )
    # modes 1-3 with raised damping, even when a case selection dropped model 1
    dm = build_design_model(
        DesignModel(modes=[1, 2, 3], zeta=[0.5, 0.05, 0.1]), nss_v1.select([14, 15])
    )
    ref = _modal_response(f, [90.0, 4100.0, 8200.0], [0.5, 0.05, 0.1], [1.0, -1.0, 1.0], 1e-5)
    np.testing.assert_allclose(dm.frequency_response(f), ref, rtol=1e-10)
    assert dm.loop_gain == 1.0 and dm.order == 6
    assert build_design_model(None, nss_v1) is nss_v1.nominal


def test_design_model_errors_are_named(nss_v1, di) -> None:
    from hddbench.controllers.sdhinf import DesignModel, build_design_model

    with pytest.raises(DesignError, match=r"mode 8 does not exist; 'nss-v1' has modes 1\.\.7"):
        build_design_model(DesignModel(modes=[1, 8]), nss_v1)
    with pytest.raises(DesignError, match=r"needs a modal plant set.*'double-integrator'"):
        build_design_model(DesignModel(modes=[1]), di)
    with pytest.raises(ValidationError, match="one damping ratio per mode"):
        DesignModel(modes=[1, 2], zeta=[0.5])
    with pytest.raises(ValidationError, match="must not repeat"):
        DesignModel(modes=[2, 2])
    with pytest.raises(ValidationError, match="finite and > 0"):
        SdhinfConfig(design_model={"modes": [1], "zeta": [0.0]})


def test_nss_configs_differ_only_in_the_implementation() -> None:
    ignore = {"name", "description", "implementation", "table"}
    datas = [yaml.safe_load((CONFIGS / n).read_text()) for n in NSS_CONFIGS]
    for name, data in zip(NSS_CONFIGS, datas, strict=True):
        SdhinfConfig(**{k: v for k, v in data.items() if k != "plant"})
        assert {k: v for k, v in data.items() if k not in ignore} == {
            k: v for k, v in datas[0].items() if k not in ignore
        }, name
    implementations = [d["implementation"] for d in datas]
    assert implementations == ["ghf", "nonuniform-4", "uniform-4", "uniform-2", "single-rate"]


@pytest.fixture(scope="module")
def nss_design(nss_v1):
    """The shipped nss-v1 design with Nf = 8 (32 in the config; same loop to 3 digits)."""
    return design(_nss_config(cells=8), nss_v1)


def test_nss_v1_design_is_stable_on_all_30_cases(nss_v1, nss_design) -> None:
    for impl in ("ghf", "nonuniform-4", "uniform-4", "uniform-2", "single-rate"):
        ctrl = (
            nss_design
            if impl == "ghf"
            else design(_nss_config(cells=8, implementation=impl, table=False), nss_v1)
        )
        assert ctrl.hold.count == {"ghf": 8, "uniform-2": 2, "single-rate": 1}.get(impl, 4)
        radii = [close_loop(p, ctrl, nss_v1.timing, 1).spectral_radius for p in nss_v1]
        assert len(radii) == 30
        assert max(radii) < 1.0 - 1e-5, (impl, int(np.argmax(radii)), max(radii))
    # margin beyond the benchmark's +-10 %: the GHF loop survives loop gains 0.8 and 1.25
    wider = nss_v1.with_loop_gains((0.8, 1.25))
    assert all(close_loop(p, nss_design, wider.timing, 1).stable for p in wider)


def test_nss_v1_implementation_table_orders_like_the_paper(nss_design) -> None:
    info = nss_design.info
    assert info["design_model"].startswith("modes (zeta) 1:0.5, 2:0.05, 3:0.1 of nss-v1")
    t = {k: v["closed_loop_hinf"] for k, v in info["implementations"].items()}
    assert t["ghf"] == pytest.approx(info["gamma_achieved"])
    # the most free hold is best; a coarser hold can only cost (Ohno & Hara section IV)
    assert t["ghf"] <= min(t["nonuniform-4"], t["uniform-4"]) * (1 + 1e-9)
    assert max(t["nonuniform-4"], t["uniform-4"]) < t["uniform-2"] < t["single-rate"]
    sig = {k: v["sigma_max_error"] for k, v in info["implementations"].items()}
    assert sig["uniform-4"] < sig["uniform-2"] < sig["single-rate"]
    json.dumps(info)


def _transfer(A, B, C, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B)


def test_plant_input_uncertainty_channel_is_eta_wt_on_the_plant_input(di) -> None:
    """z1 = eta Wt u_p with w1 at the plant input: u -> z1 is eta Wt, w1 -> y is P, and the
    effort row is z3 = effort u; the default reading keeps z1 = eta u."""
    from hddbench.controllers.sdhinf.generalised_plant import uncertainty_weight

    Ts = di.timing.sample_time
    cfg = SdhinfConfig(uncertainty_channel="plant-input", effort=0.01, eta=2.0)
    w = cfg.weights(Ts)
    gp = build_generalised_plant(w, di.nominal, Ts)
    At, Bt, Ct, _ = uncertainty_weight(w)
    P = di.nominal
    for f in (100.0, 4000.0, 4800.0):
        s = 2j * np.pi * f
        wt = _transfer(At, Bt, Ct, s)[0, 0]
        p = _transfer(P.A, P.B, P.C, s)[0, 0]
        assert _transfer(gp.A, gp.B2, gp.C1, s)[0, 0] == pytest.approx(2.0 * wt, rel=1e-9)
        assert _transfer(gp.A, gp.B1[:, :1], gp.C2, s)[0, 0] == pytest.approx(p, rel=1e-9)
        assert _transfer(gp.A, gp.B1[:, :1], gp.C1[:1], s)[0, 0] == pytest.approx(0.0, abs=1e-12)
    assert gp.D12[:, 0].tolist() == [0.0, 0.0, 0.01]
    default = build_generalised_plant(SdhinfConfig().weights(Ts), P, Ts)
    assert default.D12[:, 0].tolist() == [1.0, 0.0]


def test_design_delay_key_and_delay_errors(di) -> None:
    info = design(SdhinfConfig(cells=16, delay=0.0, table=False, implementation="ghf"), di).info
    assert info["controller_order_full"] == info["controller_order"] == 7  # no spill states
    with pytest.raises(DesignError, match="must be below Ts"):
        design(SdhinfConfig(cells=16, delay=1e-4, table=False), di)
    # every hold value must be penalised in its own period (sb10dd's D12 rank)
    with pytest.raises(DesignError, match="D12"):
        design(SdhinfConfig(cells=16, uncertainty_channel="plant-input", table=False), di)


def test_paper_config_reading_gives_the_papers_order_and_sigma_ratio(di) -> None:
    """The shipped paper config (benchmarks/study_ohno_hara.py's closest reading): order 6 and
    sigma_max(M - Btilde Hc) nonuniform / uniform near the paper's 0.080 / 0.367 = 0.22."""
    import sys

    sys.path.insert(0, str(CONFIGS.parents[1] / "benchmarks"))
    import study_ohno_hara

    row = study_ohno_hara.study_row(study_ohno_hara.paper_config(), {})
    assert row["order"] == 6 and row["order_full"] == 14
    assert 0.15 < row["ratio"] < 0.3
    assert row["split"][0] == pytest.approx(0.05, abs=1e-6)  # short first segment: not Fig. 8
    bad = study_ohno_hara.study_row(study_ohno_hara.paper_config(), {"effort": 0.0})
    assert "D12 does not have full column rank" in bad["error"]


def test_accumulator_integrator_gives_a_pole_at_one_and_a_stable_loop(di) -> None:
    """SDHINF.md section 3's alternative: the lifted accumulator. The returned controller has
    an exact pole at z = 1 (integral action: infinite DC gain), the designed loop is the
    sb10dd loop of the augmented problem, and the loop on the plant is stable."""
    cfg = SdhinfConfig(cells=16, integrator="accumulator", implementation="ghf", table=False)
    ctrl = design(cfg, di)
    poles = np.linalg.eigvals(ctrl.A)
    assert np.min(np.abs(poles - 1.0)) < 1e-12
    assert close_loop(di.nominal, ctrl, di.timing, 1).stable
    info = ctrl.info
    assert info["controller_order"] == ctrl.order == 8  # 2 + 3 (Wt) + 1 (Ws) + q-estimate + q
    assert info["implementations"]["ghf"]["closed_loop_hinf"] == pytest.approx(
        info["gamma_achieved"], rel=1e-6)
    # the e-shift design instead has its slowest pole at exp(-eps Ts), not at 1
    eps_ctrl = design(SdhinfConfig(cells=16, implementation="ghf", table=False), di)
    slow = np.max(np.abs(np.linalg.eigvals(eps_ctrl.A)))
    assert slow == pytest.approx(np.exp(-3e-3), abs=1e-5)
