"""Errors a newcomer meets (issue 23, item 8): every config error of a file at once with "did
you mean", Octave's text format and control-toolbox objects in a .mat, and the coefficients of
a designed ``kind: pid``."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.io import savemat
from scipy.io.matlab import MatlabObject
from typer.testing import CliRunner

from hddbench.cli import app
from hddbench.config import experiment_from_dict
from hddbench.controllers.interop import load_mat_system
from hddbench.controllers.pid import pid_coefficients
from hddbench.errors import MAX_LISTED_ERRORS, ConfigError, ConfigErrors

runner = CliRunner()


def _errors(res) -> list[str]:
    return [line for line in res.output.splitlines() if line.startswith("error:")]


def test_a_key_with_control_characters_is_one_line_of_its_own(tmp_path):
    """A key holding a record separator (a line break to str.splitlines) or a newline prints
    escaped, so each error stays one line (found by tests/test_fuzz.py)."""
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump({"name": "x", "plant": "nss-v1",
                                   "disturbances": {"a\x1eb": 1, "c\nd": 2, "e": 3},
                                   "controller": "nss-demo"}))
    res = runner.invoke(app, ["simulate", str(exp)])
    assert res.exit_code == 2, res.output
    lines = res.output.splitlines()
    assert all(line.startswith("error: ") for line in lines), lines
    assert any("disturbances.a\\x1eb: unknown key" in line for line in lines), lines
    assert any("disturbances.c\\nd: unknown key" in line for line in lines), lines


def test_every_error_of_a_file_at_once_with_did_you_mean(tmp_path):
    exp = tmp_path / "exp.yaml"
    exp.write_text(
        "name: typos\n"
        "plant: {set: nss-v1, case: [0]}\n"      # cases
        "disturbance: nss\n"                     # disturbances
        "controller: {kind: pid, kp: 1.0e-3, ki: 3.0e-5, kdd: 0.04}\n"  # kd (missing), kdd
        "simulation: {revoltions: 100, seeds: 0}\n"   # revolutions; seeds > 0
    )
    res = runner.invoke(app, ["simulate", str(exp)])
    assert res.exit_code == 2, res.output
    lines = _errors(res)
    expected = [
        "plant.case: unknown key; did you mean 'cases'?",
        "disturbance: unknown key; did you mean 'disturbances'?",
        "simulation.revoltions: unknown key; did you mean 'revolutions'?",
        "simulation.seeds: Input should be greater than 0 (got 0)",
        "controller.kd: required key is missing",
        "controller.kdd: unknown key; did you mean 'kd'?",
    ]
    assert len(lines) == len(expected), res.output
    for want in expected:
        assert any(line.startswith(f"error: {exp}: {want}") for line in lines), (want, lines)
    assert "(allowed here: cases, description, loop_gains, set)" in res.output
    assert "Traceback" not in res.output


def test_errors_are_listed_up_to_ten(tmp_path):
    raw = {"name": "many", "plant": "nss-v1", "controller": {"kind": "pid", "kp": 1.0,
                                                             "ki": 0.0, "kd": 0.0}}
    raw.update({f"extra{i:02d}": i for i in range(13)})
    with pytest.raises(ConfigErrors) as err:
        experiment_from_dict(raw, "many.yaml", tmp_path)
    assert len(err.value.errors) == 13 and MAX_LISTED_ERRORS == 10
    lines = str(err.value).splitlines()
    assert len(lines) == 11 and lines[-1] == "... and 3 more error(s) in many.yaml"
    assert all(line.startswith("many.yaml: extra") for line in lines[:10])
    assert isinstance(err.value, ConfigError) and err.value.key == "extra00"


def test_one_error_stays_one_line(tmp_path):
    with pytest.raises(ConfigError) as err:
        experiment_from_dict({"name": "x", "plant": "nss-v1", "controller": "missing.yaml",
                              "disturbances": "nss"}, "one.yaml", tmp_path)
    assert not isinstance(err.value, ConfigErrors) and "\n" not in str(err.value)


OCTAVE_TEXT = """# Created by Octave 8.4.0, Mon Dec 21 17:00:00 2026 UTC <user@host>
# name: num
# type: matrix
# rows: 1
# columns: 3
 0.0432 -0.0853 0.042


# name: den
# type: matrix
# rows: 1
# columns: 3
 1 -1 0


"""


def test_octave_text_save_gets_the_v7_hint(tmp_path):
    path = tmp_path / "c.mat"
    path.write_text(OCTAVE_TEXT)
    with pytest.raises(ConfigError) as err:
        load_mat_system(path)
    msg = str(err.value)
    assert "Octave's text format" in msg and "save('-v7', 'c.mat', 'num', 'den', 'Ts')" in msg
    # and through the command line, one line naming the file
    exp = tmp_path / "exp.yaml"
    exp.write_text("name: mat\nplant: nss-v1-nominal\ndisturbances: nss\n"
                   "controller: {kind: discrete, stage1: {file: c.mat}}\n")
    res = runner.invoke(app, ["simulate", str(exp), "--no-report"])
    assert res.exit_code == 2 and len(_errors(res)) == 1, res.output
    assert f"{exp}: controller.stage1.file: c.mat: this is Octave's text format" in res.output


@pytest.mark.parametrize("cls,hint", [("tf", "tfdata(Cd, 'v')"), ("ss", "ssdata(Cd)")])
def test_a_toolbox_object_in_a_mat_file_is_named(tmp_path, cls, hint):
    """Octave's control package saves a tf/ss as a class object: say so, not 'no variables'."""
    st = np.zeros((1, 1), dtype=[("num", object), ("den", object), ("tsam", object)])
    st[0, 0]["num"], st[0, 0]["den"] = np.array([[1.0, 0.5]]), np.array([[1.0, -0.5]])
    st[0, 0]["tsam"] = np.array([[3.787878787878788e-05]])
    path = tmp_path / "obj.mat"
    savemat(path, {"Cd": MatlabObject(st, cls)})
    with pytest.raises(ConfigError) as err:
        load_mat_system(path)
    msg = str(err.value)
    assert f"variable 'Cd' is a '{cls}' object" in msg and hint in msg
    assert "no variables" not in msg
    # next to the plain arrays it asks for, the object is no obstacle
    savemat(path, {"Cd": MatlabObject(st, cls), "num": [[1.0, 0.5]], "den": [[1.0, -0.5]]})
    assert load_mat_system(path).form == "num/den"


def test_design_of_a_pid_prints_its_coefficients(tmp_path):
    """The benchmark example as gains: Kp = 2/1665, Ki = 0.05/1665, Kd = 70/1665 is
    (72 z^2 - 141.95 z + 70) / 1665 / (z^2 - z) (BENCHMARK.md; configs/controllers)."""
    kp, ki, kd = 2 / 1665, 0.05 / 1665, 70 / 1665
    cfg = tmp_path / "pid.yaml"
    cfg.write_text(yaml.safe_dump({"kind": "pid", "name": "ex", "kp": kp, "ki": ki, "kd": kd,
                                   "plant": "nss-v1-nominal"}))
    res = runner.invoke(app, ["design", str(cfg), "--out", str(tmp_path / "d")])
    assert res.exit_code == 0, res.output
    num, den = pid_coefficients(kp, ki, kd)
    assert num == pytest.approx([72 / 1665, -141.95 / 1665, 70 / 1665], rel=1e-12)
    assert (f"Kp = {kp:.6g}, Ki = {ki:.6g}, Kd = {kd:.6g} [A/track]") in res.output
    assert "C1(z) = (0.0432432 z^2 - 0.0852553 z + 0.042042) / (1 z^2 - 1 z) at Ts" \
        in res.output
