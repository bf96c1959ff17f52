"""kind: dual-stage (controllers/dual_stage.py): targets met on the nominal model, S = S_v S_p,
the printed margins, and bad targets refused in one line (exit 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hddbench.cli import app
from hddbench.controllers.dual_stage import DualStageConfig, _controller, design
from hddbench.core.analysis import frequency_grid, loop_transfer, stability_margins
from hddbench.errors import ConfigError
from hddbench.problems.ieej_ds.plants import ieej_plant_set

runner = CliRunner()
CONFIG = Path(__file__).resolve().parents[1] / "configs" / "controllers" / "ieej-ds-dual-stage.yaml"


@pytest.fixture(scope="module")
def plants():
    return ieej_plant_set()


def _cfg(**kw):
    return DualStageConfig(kind="dual-stage", **{"vcm_crossover_hz": 800,
                                                 "pzt_crossover_hz": 2500, **kw})


def test_targets_met_and_sensitivity_is_the_product(plants):
    """Each decoupled loop crosses 0 dB at its target on the nominal model; with decoupling
    1 + L = (1 + L_v)(1 + L_p) where the PZT estimate (its DC gain, at Ts) matches the PZT path
    (its Ts/2 holds and notches add lag above ~300 Hz: 4 % at 500 Hz); the record's margins
    are those of a dense independent analysis."""
    ctrl = design(_cfg(), plants)
    nom, timing = plants.nominal, plants.timing
    Ts = timing.sample_time
    rec = ctrl.info
    assert rec["decoupled_loops"]["vcm"]["crossover_hz"] == pytest.approx(800, rel=1e-6)
    assert rec["decoupled_loops"]["pzt"]["crossover_hz"] == pytest.approx(2500, rel=1e-6)
    assert all(rec["cases_stable"])
    loops = _controller(_cfg(), Ts, rec["gains"]["vcm"], rec["gains"]["pzt"], None)
    f = np.geomspace(20, 300, 30)
    Lv = loop_transfer(nom, loops, timing, "vcm")(f)[0, 0]
    Lp = loop_transfer(nom, loops, timing, "pzt")(f)[0, 0]
    L = loop_transfer(nom, ctrl, timing)(f)[0, 0]
    np.testing.assert_allclose(1 + L, (1 + Lv) * (1 + Lp), rtol=0.03)
    Lc = loop_transfer(nom, ctrl, timing)
    dense = stability_margins(Lc, frequency_grid(Ts, points=8000, features=Lc.poles()))
    assert rec["margins"]["combined"]["phase_margin_deg"] == pytest.approx(
        abs(dense.phase_margin_deg), abs=0.05)
    assert rec["margins"]["combined"]["gain_margin_db"] == pytest.approx(
        abs(dense.gain_margin_db), abs=0.05)
    assert rec["margins"]["combined"]["gain_margin_db"] > 6.0
    # the hand-off: |L_vcm| = |L_pzt| there, the phase difference as recorded
    h = rec["handoff_hz"]
    a = loop_transfer(nom, ctrl, timing, "vcm")(np.array([h]))[0, 0, 0]
    b = loop_transfer(nom, ctrl, timing, "pzt")(np.array([h]))[0, 0, 0]
    assert abs(a) == pytest.approx(abs(b), rel=1e-3)
    assert rec["handoff_phase_difference_deg"] == pytest.approx(
        abs(np.angle(a / b, deg=True)), abs=0.1)


@pytest.mark.parametrize("kw,expected", [
    ({"vcm_crossover_hz": 800, "pzt_crossover_hz": 30000}, "above the Nyquist"),
    ({"vcm_crossover_hz": 2000, "pzt_crossover_hz": 1500}, "must be above the VCM's"),
    ({"vcm_crossover_hz": 6000, "pzt_crossover_hz": 9000}, "unstable on the nominal model"),
])
def test_bad_targets_are_one_line_exit_2(kw, expected, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("kind: dual-stage\nname: d\nplant: ieej-ds\n"
                   + "".join(f"{k}: {v}\n" for k, v in kw.items()))
    res = runner.invoke(app, ["design", str(cfg), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, res.output
    assert expected in res.output and len(res.output.strip().splitlines()) == 1, res.output
    assert not (tmp_path / "o").exists()


def test_design_command_prints_paths_and_handoff(tmp_path):
    res = runner.invoke(app, ["design", str(CONFIG), "--out", str(tmp_path / "d")])
    assert res.exit_code == 0, res.output
    for word in ("decoupled_loops", "combined", "handoff_hz", "handoff_phase_difference_deg",
                 "cases_stable", "sensitivity decoupling"):
        assert word in res.output


def test_a_single_actuator_plant_set_is_refused():
    from hddbench.problems.nss_common.plants import load_plant_set

    with pytest.raises(ConfigError, match="inputs vcm and pzt"):
        design(_cfg(), load_plant_set("nss-v1"))
