"""End to end through the CLI: the demo experiment, replay, and every kind of bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hddbench.cli import app

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

runner = CliRunner()
DEMO_CTRL = CONFIGS / "controllers" / "nss-demo-pid-notch.yaml"


def _experiment(tmp_path: Path, body: str, name: str = "exp.yaml") -> Path:
    shutil.copy(DEMO_CTRL, tmp_path / "ctrl.yaml")
    path = tmp_path / name
    path.write_text(body)
    return path


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "demo"
    res = runner.invoke(
        app,
        [
            "simulate",
            str(CONFIGS / "experiments" / "nss-v1-demo.yaml"),
            "--out",
            str(out),
            "--revolutions",
            "30",
            "--no-report",
        ],
    )
    assert res.exit_code == 0, res.output
    return out


def test_demo_run_writes_complete_folder(demo_run):
    for f in (
        "metrics.json",
        "metrics.csv",
        "config.yaml",
        "pes.npz",
        "run.json",
        "design.json",
        "controller.mat",
    ):
        assert (demo_run / f).exists(), f
    m = json.loads((demo_run / "metrics.json").read_text())
    assert len(m["cases"]) == 30
    keys = {
        "model",
        "loop_gain",
        "stable",
        "nrpe_3sigma",
        "rpe_pp",
        "pes_3sigma",
        "tpe_pp",
        "position_3sigma",
    }
    assert keys <= set(m["cases"][0])
    assert all(c["stable"] for c in m["cases"])
    assert {"mean", "worst"} <= set(m["summary"])
    with np.load(demo_run / "pes.npz") as z:
        assert z["pes"].shape == (30, 1, 30 * 220)
        assert list(z["labels"][:2]) == ["m01 k+0%", "m01 k+10%"]
    run = json.loads((demo_run / "run.json").read_text())
    assert run["api_version"] == 1 and len(run["config_hash"]) == 16


def test_existing_folder_is_not_overwritten(demo_run):
    before = (demo_run / "metrics.json").read_text()
    res = runner.invoke(
        app,
        [
            "simulate",
            str(CONFIGS / "experiments" / "nss-v1-demo.yaml"),
            "--out",
            str(demo_run),
            "--revolutions",
            "5",
            "--no-report",
        ],
    )
    assert res.exit_code == 2
    assert "already exists" in res.output
    assert (demo_run / "metrics.json").read_text() == before


def test_replayed_sequences_reproduce_the_generated_run(demo_run, tmp_path):
    from hddbench.problems.nss_common.disturbances import DisturbanceSpec, generate
    from hddbench.problems.nss_common.plants import NSS_TIMING

    d = generate(DisturbanceSpec(), NSS_TIMING, 30 * 220, [0])
    np.savez(
        tmp_path / "rec.npz",
        torque=d.torque[0].ravel(),
        sensor=d.sensor[0],
        flutter=d.flutter[0],
        rro=d.rro[0],
    )
    exp = _experiment(
        tmp_path,
        "name: replay\nplant: nss-v1\ncontroller: ctrl.yaml\n"
        "disturbances: {replay: rec.npz}\nsimulation: {revolutions: 30}\n",
    )
    res = runner.invoke(
        app, ["simulate", str(exp), "--out", str(tmp_path / "out"), "--no-report", "--cases", "0-2"]
    )
    assert res.exit_code == 0, res.output
    got = json.loads((tmp_path / "out" / "metrics.json").read_text())["cases"]
    ref = json.loads((demo_run / "metrics.json").read_text())["cases"][:3]
    for g, r in zip(got, ref):
        assert g["nrpe_3sigma"] == r["nrpe_3sigma"] and g["rpe_pp"] == r["rpe_pp"]


BAD_INPUTS = {
    "unknown plant": (
        "name: bad\nplant: nss-v9\ncontroller: ctrl.yaml\n",
        ["exp.yaml", "plant:", "unknown plant set 'nss-v9'", "allowed: ", "nss-v1"],
    ),
    "missing key": ("name: bad\nplant: nss-v1\n", ["exp.yaml", "controller:", "missing"]),
    "wrong type": (
        "name: bad\nplant: nss-v1\ncontroller: ctrl.yaml\nsimulation: {revolutions: many}\n",
        ["exp.yaml", "simulation.revolutions", "valid integer", "'many'"],
    ),
    "misspelt key": (
        "name: bad\nplant: nss-v1\ncontroller: ctrl.yaml\nsimulaton: {revolutions: 3}\n",
        ["exp.yaml", "simulaton", "unknown key"],
    ),
    "improper controller": (
        "name: bad\nplant: nss-v1\ncontroller:\n  kind: discrete\n"
        "  stage1: {num: [1, 2, 3, 4], den: [1, 0, 0]}\n",
        ["exp.yaml", "controller.stage1", "not proper", "deg(num) <= deg(den)"],
    ),
    "unknown controller kind": (
        "name: bad\nplant: nss-v1\ncontroller: {kind: cra-pd}\n",
        ["exp.yaml", "controller.kind", "did you mean 'cra-pid'", "allowed:"],
    ),
    "bad YAML": ("name: bad\nplant: [nss-v1\n", ["exp.yaml", "invalid YAML", "line"]),
    "replay of the wrong length": (
        "name: bad\nplant: nss-v1\ncontroller: ctrl.yaml\ndisturbances: {replay: short.npz}\n"
        "simulation: {revolutions: 10}\n",
        ["short.npz", "array 'torque'", "needs 4400"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_clear_line_and_exit_2(tmp_path, case):
    body, expected = BAD_INPUTS[case]
    exp = _experiment(tmp_path, body)
    np.savez(
        tmp_path / "short.npz",
        torque=np.zeros(100),
        sensor=np.zeros(50),
        flutter=np.zeros(50),
        rro=np.zeros(50),
    )
    out = tmp_path / "out"
    res = runner.invoke(app, ["simulate", str(exp), "--out", str(out)])
    assert res.exit_code == 2, res.output
    text = res.output.strip()
    assert "Traceback" not in text
    assert len(text.splitlines()) == 1, text
    for piece in expected:
        assert piece in text, (piece, text)
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_unknown_cases_option(tmp_path):
    exp = _experiment(tmp_path, "name: x\nplant: nss-v1\ncontroller: ctrl.yaml\n")
    res = runner.invoke(app, ["simulate", str(exp), "--cases", "m42", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "--cases" in res.output and "matches no case" in res.output


def test_list_names_plant_sets_and_kinds():
    res = runner.invoke(app, ["list"])
    assert res.exit_code == 0
    for name in ("nss-v1", "nss-v2", "cra-2nd-order", "double-integrator", "discrete"):
        assert name in res.output


def test_design_writes_design_json_and_mat(tmp_path):
    from scipy.io import loadmat

    out = tmp_path / "d"
    res = runner.invoke(
        app, ["design", str(CONFIGS / "controllers" / "cra-pid-k1.yaml"), "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    rec = json.loads((out / "design.json").read_text())
    for key in ("kind", "parameters", "continuous", "discrete", "state_space", "hold_schedule"):
        assert key in rec, key
    assert rec["kind"] == "cra-pid"
    assert {"Kp", "Ki", "Kd", "A", "tau", "alpha", "k"} <= set(rec["parameters"])
    assert rec["parameters"]["Kp"] == pytest.approx(8.1332e-4, rel=1e-4)
    assert rec["hold_schedule"] == [0.5, 0.5]
    mat = loadmat(out / "controller.mat")
    np.testing.assert_allclose(mat["A"], rec["state_space"]["A"])
    assert "stable on all 30 cases" in res.output


def test_design_of_the_demo_controller_file(tmp_path):
    res = runner.invoke(app, ["design", str(DEMO_CTRL), "--out", str(tmp_path / "d")])
    assert res.exit_code == 0, res.output
    rec = json.loads((tmp_path / "d" / "design.json").read_text())
    assert rec["kind"] == "discrete" and len(rec["state_space"]["A"]) == 10


CRA_BAD = {
    "alpha <= 0": ("tau: 0.0016\nalpha: [1.2, -6, 6]\n", ["alpha.1", "greater than 0"]),
    "tau <= 0": ("tau: 0\nalpha: [1.2, 6, 6]\n", ["tau", "greater than 0"]),
    "k outside (0, inf)": ("tau: 0.0016\nalpha: [1.2, 6, 6]\nk: 0\n", ["k:", "greater than 0"]),
    "order not covered": ("tau: 0.0016\nalpha: [1.2, 6]\n", ["alpha", "exactly 3"]),
}


@pytest.mark.parametrize("case", sorted(CRA_BAD))
def test_cra_design_bad_input(tmp_path, case):
    body, expected = CRA_BAD[case]
    path = tmp_path / "c.yaml"
    path.write_text("kind: cra-pid\n" + body)
    res = runner.invoke(app, ["design", str(path), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, res.output
    assert len(res.output.strip().splitlines()) == 1 and "c.yaml" in res.output
    for piece in expected:
        assert piece in res.output
    assert not (tmp_path / "o").exists()


def test_short_run_on_a_60_sector_drive_writes_the_full_report(tmp_path):
    """Ohno & Hara's setting: fewer samples than the Welch NFFT, a 4-segment hold."""
    out = tmp_path / "oh"
    res = runner.invoke(app, ["simulate", str(CONFIGS / "experiments" / "sdhinf-ohno-hara.yaml"),
                              "--out", str(out), "--revolutions", "40"])
    assert res.exit_code == 0, res.output
    for f in ("report.md", "pes_psd.png", "sensitivity.png", "hold_function.png",
              "generalized_hold.png"):
        assert (out / f).exists(), f
    rec = json.loads((out / "design.json").read_text())
    impl = rec["implementations"]
    assert impl["nonuniform-4"]["sigma_max_error"] < impl["uniform-4"]["sigma_max_error"]


def test_experiment_with_a_plant_file(tmp_path):
    exp = _experiment(tmp_path, f"name: pf\nplant: {CONFIGS / 'plants' / 'nss-v1-wide-gain.yaml'}\n"
                      "controller: ctrl.yaml\nsimulation: {revolutions: 5}\n")
    res = runner.invoke(app, ["simulate", str(exp), "--out", str(tmp_path / "o"), "--no-report"])
    assert res.exit_code == 0, res.output
    cases = json.loads((tmp_path / "o" / "metrics.json").read_text())["cases"]
    assert len(cases) == 50 and {c["loop_gain"] for c in cases} == {0.8, 0.9, 1.0, 1.1, 1.2}
    (tmp_path / "bad.yaml").write_text("set: nss-v1\nloop_gain: [1.0]\n")
    exp2 = _experiment(tmp_path, "name: pf\nplant: bad.yaml\ncontroller: ctrl.yaml\n", "e2.yaml")
    res = runner.invoke(app, ["simulate", str(exp2), "--out", str(tmp_path / "o2")])
    assert res.exit_code == 2 and "bad.yaml: loop_gain: unknown key" in res.output


def test_version_prints_the_installed_version():
    """``hddbench --version``: the installed distribution's version, which is pyproject's."""
    import re
    import subprocess
    import sys
    from importlib.metadata import version

    repo = Path(__file__).resolve().parents[1]
    res = subprocess.run([sys.executable, "-m", "hddbench", "--version"], capture_output=True,
                         text=True, cwd=repo, timeout=120)
    assert res.returncode == 0, res.stderr
    declared = re.search(r'^version = "([^"]+)"', (repo / "pyproject.toml").read_text(), re.M)[1]
    assert res.stdout.strip() == f"hddbench {version('hddbench')}" == f"hddbench {declared}"
