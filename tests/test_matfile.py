"""MATLAB/Octave interop: ``file:`` in ``kind: discrete``, controller.mat, and a real Octave.

The Octave tests run whenever ``octave-cli`` (or ``octave``) and its control package are on
the machine (``.ci/run`` installs them); they are skipped otherwise.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.io import loadmat, savemat
from typer.testing import CliRunner

import hddbench
from hddbench.cli import app
from hddbench.controllers.baseline import NSS_DEMO_PID_DEN, NSS_DEMO_PID_NUM, benchmark_notch_stage

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
TS = 60.0 / 7200.0 / 220.0
CASES = [0, 4, 14]
REVS = 20
NOTCHES = yaml.safe_load((CONFIGS / "controllers" / "nss-demo-pid-notch.yaml").read_text())[
    "stage2"
]
runner = CliRunner()


def _experiment(folder: Path, controller: dict, name: str = "exp") -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump({
        "name": name,
        "plant": {"set": "nss-v1", "cases": CASES},
        "controller": controller,
        "simulation": {"revolutions": REVS},
    }))
    return path


def _metrics(path: Path) -> dict:
    return hddbench.run(path, analyse=False).metrics


# ------------------------------------------------------------------------------ file: (scipy)
def test_mat_num_den_equals_yaml_coefficients(tmp_path):
    savemat(tmp_path / "pid.mat", {"num": np.array(NSS_DEMO_PID_NUM),
                                   "den": np.array(NSS_DEMO_PID_DEN), "Ts": TS})
    A, B, C, D = benchmark_notch_stage()
    savemat(tmp_path / "notch.mat", {"A": A, "B": B, "C": C, "D": D, "Ts": TS / 2})
    from_file = _metrics(_experiment(tmp_path, {
        "kind": "discrete", "stage1": {"file": "pid.mat"},
        "stage2": {"rate_multiple": 2, "file": "notch.mat"}}, "f"))
    coeffs = _metrics(_experiment(tmp_path, {
        "kind": "discrete",
        "stage1": {"num": list(NSS_DEMO_PID_NUM), "den": list(NSS_DEMO_PID_DEN)},
        "stage2": NOTCHES}, "c"))
    assert from_file == coeffs


def test_mat_variable_names_are_configurable(tmp_path):
    savemat(tmp_path / "k.mat", {"Nc": np.array(NSS_DEMO_PID_NUM),
                                 "Dc": np.array(NSS_DEMO_PID_DEN), "Tsamp": TS})
    ctrl = {"kind": "discrete", "stage2": NOTCHES,
            "stage1": {"file": "k.mat", "variables": {"num": "Nc", "den": "Dc", "Ts": "Tsamp"}}}
    coeffs = {"kind": "discrete", "stage2": NOTCHES,
              "stage1": {"num": list(NSS_DEMO_PID_NUM), "den": list(NSS_DEMO_PID_DEN)}}
    assert _metrics(_experiment(tmp_path, ctrl, "a")) == _metrics(_experiment(tmp_path, coeffs))


def test_design_controller_mat_loads_back_as_the_same_controller(tmp_path):
    """controller.mat of `hddbench design` (lifted, 2 hold segments) is a valid file: input."""
    res = runner.invoke(app, ["design", str(CONFIGS / "controllers" / "nss-demo-pid-notch.yaml"),
                              "--out", str(tmp_path / "d")])
    assert res.exit_code == 0, res.output
    back = hddbench.design({"kind": "discrete", "stage1": {"file": str(tmp_path / "d" /
                                                                       "controller.mat")}})
    orig = hddbench.design(CONFIGS / "controllers" / "nss-demo-pid-notch.yaml")
    assert back.hold.segments == (0.5, 0.5)
    for k in "ABCD":
        assert np.array_equal(getattr(back, k), getattr(orig, k)), k


def _cli(args: list[str]) -> tuple[int, str]:
    res = runner.invoke(app, args)
    return res.exit_code, res.output


@pytest.mark.parametrize(
    "content, variables, message",
    [
        ({"x": 1.0, "y": 2.0}, None,
         "no variables 'num' and 'den' nor 'A', 'B', 'C', 'D' (file holds: x, y)"),
        ({"num": [1.0]}, {"num": "num", "den": "Dc"},
         "no variables 'num' and 'Dc'"),
        ({"num": [1.0, 0.0, 0.0], "den": [1.0, -1.0]}, None,
         "not proper: numerator degree 2 > denominator degree 1"),
        ({"A": np.eye(2) * 0.5, "B": np.eye(2), "C": np.ones((1, 2)), "D": np.zeros((1, 2))},
         None, "the system has 2 inputs; hddbench controllers are SISO"),
        ({"num": [1.0], "den": [1.0, -0.5], "Ts": 1e-4}, None,
         "the file's Ts = 0.0001 s but this stage runs at 3.787878788e-05 s"),
    ],
    ids=["no variables", "renamed variable missing", "non-proper", "MIMO", "wrong Ts"],
)
def test_bad_mat_files_give_one_clear_error(tmp_path, content, variables, message):
    savemat(tmp_path / "bad.mat", content)
    stage1 = {"file": "bad.mat", **({"variables": variables} if variables else {})}
    exp = _experiment(tmp_path, {"kind": "discrete", "stage1": stage1})
    code, out = _cli(["simulate", str(exp), "--out", str(tmp_path / "run"), "--no-report"])
    assert code == 2, out
    text = " ".join(out.split())
    assert message in text and "Traceback" not in out
    assert not (tmp_path / "run").exists()
    with pytest.raises(hddbench.ConfigError, match="stage1|bad.mat: Ts"):
        hddbench.run(exp)


def test_missing_mat_file_names_the_key(tmp_path):
    exp = _experiment(tmp_path, {"kind": "discrete", "stage1": {"file": "nothere.mat"}})
    with pytest.raises(hddbench.ConfigError, match=r"controller\.stage1\.file: \.mat file "
                                                   r"'nothere\.mat' not found"):
        hddbench.run(exp)


def test_file_and_coefficients_together_are_refused(tmp_path):
    savemat(tmp_path / "k.mat", {"num": [1.0], "den": [1.0]})
    exp = _experiment(tmp_path, {"kind": "discrete",
                                 "stage1": {"file": "k.mat", "num": [1.0], "den": [1.0]}})
    with pytest.raises(hddbench.ConfigError, match="either file or coefficients"):
        hddbench.run(exp)


# ------------------------------------------------------------------------------ a real Octave
def _octave() -> str | None:
    exe = shutil.which("octave-cli") or shutil.which("octave")
    if exe is None:
        return None
    probe = subprocess.run([exe, "--no-gui", "--quiet", "--norc", "--eval",
                            "pkg load control; disp(isdt(ss(1, 1, 1, 0, 0.1)))"],
                           capture_output=True, text=True, timeout=120)
    return exe if probe.returncode == 0 and probe.stdout.strip() == "1" else None


OCTAVE = _octave()
if OCTAVE is None and os.environ.get("HDDBENCH_REQUIRE_OCTAVE") == "1":
    raise RuntimeError("HDDBENCH_REQUIRE_OCTAVE=1 but octave-cli with the control package is "
                       "not usable")
needs_octave = pytest.mark.skipif(OCTAVE is None, reason="octave with its control package "
                                  "is not installed (.ci/run installs it)")


def _run_octave(script: str, cwd: Path) -> str:
    assert OCTAVE is not None
    res = subprocess.run([OCTAVE, "--no-gui", "--quiet", "--norc", "--eval",
                          "pkg load control;\n" + script],
                         cwd=cwd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return res.stdout


@needs_octave
def test_octave_saved_controller_equals_its_yaml_coefficients(tmp_path):
    """Octave designs a PID (c2d Tustin) and saves it; hddbench's file: == the same numbers."""
    script = f"""
    Ts = {TS!r};
    s = tf('s');
    Kp = 8.1336e-4; Ki = 0.57532; Kd = 1.0423e-6; N = 2.6435e4;
    Cd = c2d(Kp + Ki / s + Kd * s / (1 + s / N), Ts, 'tustin');
    [num, den] = tfdata(Cd, 'v');
    save('-v7', 'pid_tf.mat', 'num', 'den', 'Ts');
    [Ak, Bk, Ck, Dk] = ssdata(ss(Cd));
    save('-v7', 'pid_ss.mat', 'Ak', 'Bk', 'Ck', 'Dk', 'Ts');
    printf('num %.17g\\n', num); printf('den %.17g\\n', den);
    printf('A %.17g\\n', Ak'); printf('B %.17g\\n', Bk); printf('C %.17g\\n', Ck);
    printf('D %.17g\\n', Dk);
    """
    lines = _run_octave(script, tmp_path).split("\n")
    vals: dict[str, list[float]] = {}
    for ln in lines:
        if ln.strip():
            k, v = ln.split()
            vals.setdefault(k, []).append(float(v))
    n = len(vals["B"])
    tf_yaml = {"kind": "discrete", "stage2": NOTCHES,
               "stage1": {"num": vals["num"], "den": vals["den"]}}
    ss_yaml = {"kind": "discrete", "stage2": NOTCHES,
               "stage1": {"A": np.reshape(vals["A"], (n, n)).tolist(), "B": vals["B"],
                          "C": vals["C"], "D": vals["D"][0]}}
    tf_file = {"kind": "discrete", "stage2": NOTCHES, "stage1": {"file": "pid_tf.mat"}}
    ss_file = {"kind": "discrete", "stage2": NOTCHES, "stage1": {
        "file": "pid_ss.mat", "variables": {"A": "Ak", "B": "Bk", "C": "Ck", "D": "Dk"}}}
    m_tf = _metrics(_experiment(tmp_path, tf_yaml, "tfy"))
    assert _metrics(_experiment(tmp_path, tf_file, "tff")) == m_tf
    assert _metrics(_experiment(tmp_path, ss_file, "ssf")) == _metrics(
        _experiment(tmp_path, ss_yaml, "ssy"))
    # the same PID as hddbench's CRA-PID k = 1 design: a stable loop with sensible figures
    assert all(c["stable"] for c in json.loads(json.dumps(m_tf))["cases"])


@needs_octave
@pytest.mark.parametrize("config", ["cra-pid-k1.yaml", "single-rate"])
def test_controller_mat_has_the_same_frequency_response_in_octave(tmp_path, config):
    """ss(A, B, C, D, Ts) of controller.mat in Octave == Controller.frequency_response (1e-9)."""
    if config == "single-rate":
        path = tmp_path / "pid.yaml"
        path.write_text(yaml.safe_dump({"kind": "discrete", "name": "pid", "stage1": {
            "num": list(NSS_DEMO_PID_NUM), "den": list(NSS_DEMO_PID_DEN)}}))
    else:
        path = CONFIGS / "controllers" / config
    code, out = _cli(["design", str(path), "--out", str(tmp_path / "d")])
    assert code == 0, out
    ctrl = hddbench.design(path)
    f = np.array([1.0, 10.0, 100.0, 520.0, 1000.0, 3000.0, 4100.0, 5000.0, 8200.0, 12000.0])
    mat = loadmat(tmp_path / "d" / "controller.mat")
    assert mat["C"].shape[0] == ctrl.hold.count
    script = f"""
    load('d/controller.mat');
    sys = ss(A, B, C, D, Ts);
    f = [{' '.join(repr(float(x)) for x in f)}];
    H = freqresp(sys, 2 * pi * f);
    for i = 1:size(H, 1)
      for k = 1:numel(f)
        printf('%d %d %.17g %.17g\\n', i, k, real(H(i, 1, k)), imag(H(i, 1, k)));
      end
    end
    printf('Ts %.17g\\n', sys.Ts);
    """
    out = _run_octave(script, tmp_path)
    resp = np.zeros((ctrl.hold.count, f.size), complex)
    for ln in out.strip().split("\n"):
        parts = ln.split()
        if parts[0] == "Ts":
            assert float(parts[1]) == ctrl.sample_time
            continue
        i, k, re, im = int(parts[0]), int(parts[1]), float(parts[2]), float(parts[3])
        resp[i - 1, k - 1] = re + 1j * im
    ours = ctrl.frequency_response(f)
    assert np.max(np.abs(resp - ours) / np.abs(ours)) < 1e-9
