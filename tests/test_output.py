"""Output for people and for CI: unstable cases labelled everywhere, --fail-on-unstable,
untruncated tables in logs, --format csv|json|md, check --junit and --against-design, and the
warnings of compare (issue 23, items 4-6)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml

from hddbench.core.metrics import METRICS

ROOT = Path(__file__).resolve().parents[1]
DEMO = yaml.safe_load((ROOT / "configs" / "controllers" / "nss-demo-pid-notch.yaml").read_text())
# m01 k+0% and m05 k+0% of nss-v1: the example controller with its PID gain x1.5 is stable on
# m01 and unstable on m05 (spectral radius > 1), the set of 30 has 15 unstable cases.
CASES = [0, 12]


def _experiment(folder: Path, gain: float, name: str = "ux-out", revolutions: int = 20,
                cases: list[int] = CASES) -> Path:
    ctrl = dict(DEMO, name=f"pid-notch-x{gain}")
    ctrl["stage1"] = dict(DEMO["stage1"], num=[gain * x for x in DEMO["stage1"]["num"]])
    exp = {"name": name, "plant": {"set": "nss-v1", "cases": cases}, "disturbances": "nss",
           "controller": ctrl, "simulation": {"revolutions": revolutions, "seeds": 1}}
    path = folder / f"{name}-x{gain}-{revolutions}.yaml"
    path.write_text(yaml.safe_dump(exp, sort_keys=False))
    return path


def _hddbench(*args: str, stdout: Path | None = None) -> subprocess.CompletedProcess[str]:
    """The CLI in a subprocess, stdout to a file when given (not a terminal, as in a CI log)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="80")
    cmd = [sys.executable, "-m", "hddbench", *args]
    if stdout is None:
        return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    with stdout.open("w") as fh:
        res = subprocess.run(cmd, stdout=fh, stderr=subprocess.PIPE, text=True, env=env,
                             cwd=ROOT)
    res.stdout = stdout.read_text()
    return res


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run A (gain x1.5, with report, --fail-on-unstable, stdout to a file) and run B (x1.6,
    the changed design, loop analysis without report)."""
    tmp = tmp_path_factory.mktemp("ux")
    a, b = tmp / "a", tmp / "b"
    res_a = _hddbench("simulate", str(_experiment(tmp, 1.5)), "--out", str(a),
                      "--fail-on-unstable", stdout=tmp / "a.log")
    res_b = _hddbench("simulate", str(_experiment(tmp, 1.6)), "--out", str(b), "--no-report",
                      "--margins")
    assert res_b.returncode == 0, res_b.stderr
    return {"tmp": tmp, "a": a, "b": b, "res_a": res_a}


def test_unstable_case_leads_the_summary_and_fails_on_request(runs):
    res, a = runs["res_a"], runs["a"]
    assert res.returncode == 1, res.stderr  # --fail-on-unstable, after everything was written
    assert "--fail-on-unstable: 1/2 cases UNSTABLE: exit 1" in res.stderr
    lines = res.stdout.splitlines()
    assert lines[0] == "1/2 cases UNSTABLE (mean and worst are over the 1 stable case)"
    row = next(line for line in lines if "m05 k+0%" in line)
    assert "UNSTABLE" in row and row.count(" - ") + row.count("│       - ") >= 1
    assert next(line for line in lines if "m01 k+0%" in line).split("│")[2].strip() == "yes"
    assert next(line for line in lines if line.startswith("│ mean")).split("│")[2].strip() \
        == "1/2"
    md = (a / "report.md").read_text()
    assert md.split("## Summary\n\n", 1)[1].startswith(
        "**1/2 cases UNSTABLE (mean and worst are over the 1 stable case).** UNSTABLE: m05 k+0%.")
    assert "| m05 k+0% | **UNSTABLE** |" in md
    assert "bode_open_loop.png" in md and "(1/2 cases UNSTABLE, red dashed)" in md
    assert "Figures not drawn" not in md  # the nominal case is stable: every figure drawn
    metrics = json.loads((a / "metrics.json").read_text())
    assert [c["stable"] for c in metrics["cases"]] == [True, False]


def test_without_the_flag_an_unstable_run_exits_0(runs):
    res = _hddbench("predict", str(_experiment(runs["tmp"], 1.5)))
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[0].startswith("1/2 cases UNSTABLE")
    bad = _hddbench("predict", str(_experiment(runs["tmp"], 1.5)), "--fail-on-unstable")
    assert bad.returncode == 1 and "1/2 cases UNSTABLE: exit 1" in bad.stderr


def test_figures_label_the_unstable_cases():
    import hddbench
    from hddbench import figures

    run = hddbench.evaluate(
        {"kind": "discrete", "name": "x1.5", "stage1": dict(
            DEMO["stage1"], num=[1.5 * x for x in DEMO["stage1"]["num"]]),
         "stage2": DEMO["stage2"]},
        plant={"set": "nss-v1", "cases": CASES}, revolutions=20)

    def legend(fig):
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + list(fig.legends)
        return [t.get_text() for lg in legends for t in lg.get_texts()]

    assert "UNSTABLE cases (1)" in legend(figures.bode_open_loop(run))
    sens = legend(figures.sensitivity(run))
    assert "S UNSTABLE cases (1)" in sens and "T UNSTABLE cases (1)" in sens
    cases = figures.cases(run)
    assert "UNSTABLE (ringed in its loop gain's colour)" in legend(cases)
    assert cases.axes[1].get_xlabel() == "plant model\nUNSTABLE: m05 k+0%"
    assert "1/2 cases UNSTABLE" in cases.axes[0].get_title()
    bode = figures.bode_open_loop(run)  # the worst-margin case is the only other stable one
    assert not any(t.startswith("worst margin") for t in legend(bode))
    assert [line.get_linestyle() for line in bode.axes[1].get_lines()][:1] != ["None"]


def test_unstable_nominal_lists_the_figures_not_drawn(tmp_path):
    """Nominal case unstable: report.md names each PES figure it could not draw, and why."""
    out = tmp_path / "run"
    res = _hddbench("simulate", str(_experiment(tmp_path, 1.5, cases=[12])), "--out", str(out))
    assert res.returncode == 0, res.stderr
    md = (out / "report.md").read_text()
    assert "**Figures not drawn (or drawn in part):**" in md
    for name in ("pes_time", "pes_psd", "histograms"):
        assert not (out / f"{name}.png").exists()
        assert f"- `{name}.png`: the nominal case m05 k+0% is UNSTABLE (spectral radius 1." in md
    assert "**1/1 case UNSTABLE (no stable case: no mean or worst).**" in md


def test_format_json_csv_md_carry_every_figure(runs):
    exp = _experiment(runs["tmp"], 1.5)
    metrics = json.loads((runs["a"] / "metrics.json").read_text())
    out = runs["tmp"] / "fmt"
    res = _hddbench("simulate", str(exp), "--out", str(out), "--no-report", "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)  # stdout is the JSON document alone ("wrote" went to stderr)
    assert "wrote" in res.stderr
    assert doc["lead"] == "1/2 cases UNSTABLE (mean and worst are over the 1 stable case)"
    assert doc["notes"] == ["UNSTABLE: m05 k+0%"]
    rows = {r["case"]: r for r in doc["rows"]}
    assert rows["m05 k+0%"]["stable"] is False and rows["m05 k+0%"]["nrpe_3sigma"] is None
    for key in ("nrpe_3sigma", "rpe_pp", "pes_3sigma", "tpe_pp", "position_3sigma"):
        assert rows["m01 k+0%"][key] == metrics["cases"][0][key]  # full precision, same bits
        assert rows["mean"][key] == metrics["summary"]["mean"][key]
    res = _hddbench("simulate", str(exp), "--out", str(out), "--no-report", "--force",
                    "--format", "csv")
    assert res.returncode == 0, res.stderr
    table = list(csv.DictReader(io.StringIO(res.stdout)))
    assert [r["case"] for r in table] == ["m01 k+0%", "m05 k+0%", "mean", "worst"]
    assert float(table[0]["rpe_pp"]) == metrics["cases"][0]["rpe_pp"]
    assert table[1]["stable"] == "False" and table[1]["rpe_pp"] == ""
    assert "1/2 cases UNSTABLE" in res.stderr  # the lead is not CSV: on stderr
    res = _hddbench("simulate", str(exp), "--out", str(out), "--no-report", "--force",
                    "--format", "md")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("**1/2 cases UNSTABLE (mean and worst are over the 1 stable")
    assert "| m05 k+0% | UNSTABLE | - | - | - | - | - |" in res.stdout
    bad = _hddbench("simulate", str(exp), "--format", "xml")
    assert bad.returncode == 2 and "--format" in bad.stderr and "table, csv, json, md" in bad.stderr


def test_predict_format_json(runs):
    res = _hddbench("predict", str(_experiment(runs["tmp"], 1.5)), "--format", "json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert [r["stable"] for r in doc["rows"][:2]] == [True, False]
    assert [c["key"] for c in doc["columns"]] == ["case", "stable", "nrpe_3sigma", "rpe_pp",
                                                  "pes_3sigma", "position_3sigma"]


def test_check_in_a_log_is_not_truncated_and_junit_has_one_case_per_figure(runs):
    tmp, a = runs["tmp"], runs["a"]
    base = tmp / "a.json"
    assert _hddbench("baseline", str(a), "--to", str(base), "--force").returncode == 0
    res = _hddbench("check", str(a), "--baseline", str(base), "--junit", str(tmp / "j.xml"),
                    stdout=tmp / "check.log")
    assert res.returncode == 0, res.stderr
    assert "…" not in res.stdout  # rich's ellipsis: nothing cut, though COLUMNS=80
    assert max(len(line) for line in res.stdout.splitlines()) > 80
    for name in ("max_intersample_sensitivity_db", "position_3sigma", "delay_margin_s"):
        assert f" {name} " in res.stdout
    doc = json.loads(_hddbench("check", str(a), "--baseline", str(base), "--format",
                               "json").stdout)
    figures = doc["experiments"][0]["figures"]
    assert doc["exit_code"] == 0 and len(figures) > 20
    root = ET.parse(tmp / "j.xml").getroot()
    assert root.tag == "testsuites"
    cases = root.findall("./testsuite/testcase")
    assert len(cases) == len(figures) == int(root.get("tests"))
    assert root.get("failures") == "0" and root.get("errors") == "0"
    names = {c.get("name") for c in cases}
    assert "nrpe_3sigma on case 'm01 k+0%'" in names and "rpe_pp on worst over cases" in names


def test_check_against_design_judges_each_figure_with_its_tolerance(runs):
    tmp, a, b = runs["tmp"], runs["a"], runs["b"]
    base = tmp / "a-design.json"
    assert _hddbench("baseline", str(a), "--to", str(base), "--force").returncode == 0
    refused = _hddbench("check", str(b), "--baseline", str(base))
    assert refused.returncode == 2 and "add --against-design" in refused.stderr
    res = _hddbench("check", str(b), "--baseline", str(base), "--against-design", "--format",
                    "json", "--rtol", "0.01", "--junit", str(tmp / "d.xml"))
    doc = json.loads(res.stdout)
    exp = doc["experiments"][0]
    assert exp["against_design"] and "a changed design" in exp["notes"][0]
    base_rec = json.loads(base.read_text())
    run_m = json.loads((b / "metrics.json").read_text())
    judged = 0
    for f in exp["figures"]:  # each verdict recomputed here from the two values and 1 %
        if f["scope"] == "case":
            assert f["case"] == "m01 k+0%"  # m05 k+0% is unstable in both: not judged
            bv = base_rec["cases"][0][f["metric"]]
            rv = run_m["cases"][0][f["metric"]]
        else:
            bv = base_rec["summary"][f["scope"]][f["metric"]]
            rv = run_m["summary"][f["scope"]][f["metric"]]
        assert (f["baseline"], f["run"]) == (bv, rv)
        assert math.isclose(f["allowed"], 0.01 * abs(bv))
        worse_by = (rv - bv) if METRICS[f["metric"]].better == "lower" else (bv - rv)
        want = ("worse" if worse_by > 0.01 * abs(bv) else
                "better" if -worse_by > 0.01 * abs(bv) else "same")
        assert f["verdict"] == want, f
        judged += 1
    assert judged == 3 * len(base_rec["metrics"])  # the stable case, its mean and worst
    verdicts = [f["verdict"] for f in exp["figures"]]
    assert res.returncode == (1 if "worse" in verdicts else 0)
    assert {"worse", "better"} & set(verdicts)  # a 7 % gain change moves the figures
    xml_root = ET.parse(tmp / "d.xml").getroot()
    assert int(xml_root.get("failures")) == verdicts.count("worse")
    table = _hddbench("check", str(b), "--baseline", str(base), "--against-design", "--rtol",
                      "0.01")
    assert "changed design:" in table.stdout


def test_compare_warns_when_runs_differ(runs, tmp_path):
    short = tmp_path / "short"
    res = _hddbench("simulate", str(_experiment(tmp_path, 1.5, revolutions=10, cases=[0])),
                    "--out", str(short), "--margins", "--no-report")
    assert res.returncode == 0, res.stderr
    res = _hddbench("compare", str(runs["a"]), str(short), "--out", str(tmp_path / "cmp"),
                    "--format", "json")
    assert res.returncode == 0, res.stderr
    assert "warning: the runs differ in revolutions: a 20, short 10" in res.stderr
    assert "warning: the runs differ in cases: a 2 case(s), short 1 case(s)" in res.stderr
    doc = json.loads(res.stdout)
    assert [r["run"] for r in doc["rows"]] == ["a", "short"]
    assert doc["rows"][0]["stable"] == "1/2"
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert "**Warning:** the runs differ in revolutions" in md
    same = _hddbench("compare", str(runs["a"]), str(runs["a"]), "--out", str(tmp_path / "c2"))
    assert same.returncode == 0 and "warning" not in same.stderr


def test_run_figures_worst_margin_unwrapped_phase_cumulative_3sigma():
    """bode_open_loop names the worst-margin case and draws the phase as unwrapped lines;
    pes_psd carries the cumulative 3σ, ending near the PES 3σ; the histogram's 3σ is a legend
    entry (no text under its line); controller_bode is C(z) (checked against np.polyval)."""
    import hddbench
    from hddbench import figures
    from hddbench.controllers.pid import pid_coefficients
    from hddbench.problems.nss_tf.figures import run_data
    from hddbench.problems.nss_tf.report import controller_response, cumulative_3sigma

    demo = {"kind": "discrete", "name": "demo", "stage1": DEMO["stage1"],
            "stage2": DEMO["stage2"]}
    run = hddbench.evaluate(demo, plant={"set": "nss-v1", "cases": CASES}, revolutions=40)

    def legend(fig):
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + list(fig.legends)
        return [t.get_text() for lg in legends for t in lg.get_texts()]

    bode = figures.bode_open_loop(run)
    m05 = run.metrics["cases"][1]
    assert m05["max_sensitivity_db"] > run.metrics["cases"][0]["max_sensitivity_db"]
    assert f"worst margin: m05 k+0% (|S|max {m05['max_sensitivity_db']:.1f} dB, GM " \
        f"{m05['gain_margin_db']:.2f} dB, PM {m05['phase_margin_deg']:.1f}°)" in legend(bode)
    phase = [ln for ln in bode.axes[1].get_lines() if ln.get_linestyle() == "-"
             and len(ln.get_xdata()) > 100]
    y = np.asarray(phase[0].get_ydata(), float)
    assert -360 < y[0] <= 0 and np.nanmin(y) < -360  # unwrapped below one turn
    psd = figures.pes_psd(run)
    cum = [t for t in legend(psd) if t.startswith("cumulative 3σ, PES")]
    an = run_data(run).analysis
    c = cumulative_3sigma(an.psd_frequency_hz, an.psd_pes[0])
    assert cum == [f"cumulative 3σ, PES (right axis): {c[-1]:.2f} %TP"]
    assert c[-1] == pytest.approx(run.metrics["cases"][0]["pes_3sigma"], rel=0.05)
    hist = figures.histograms(run)
    assert all(not ax.texts for ax in hist.axes)
    assert any(t.startswith("mean ± 3σ, 3σ = ") for t in legend(hist))
    # the controller's response: a single-rate PID is its polynomial ratio in z
    kp, ki, kd = 2 / 1665, 0.05 / 1665, 70 / 1665
    pid = hddbench.evaluate({"kind": "pid", "name": "p", "kp": kp, "ki": ki, "kd": kd,
                             "notch": False}, plant="nss-v1-nominal", revolutions=20)
    data = run_data(pid)
    f = np.array([10.0, 100.0, 1000.0, 5000.0])
    resp, note = controller_response(data, f)
    z = np.exp(2j * np.pi * f * data.analysis.sample_time)
    num, den = pid_coefficients(kp, ki, kd)
    np.testing.assert_allclose(resp, np.polyval(num, z) / np.polyval(den, z), rtol=1e-9)
    assert note.startswith("single-rate")
    assert "controller p" in figures.all_figures(pid)["controller_bode"].axes[0].get_title()


def test_sweep_models_are_named_by_their_perturbed_values():
    """models.png's x axis: a model per fn factor reads 'fn 0.9', not 'model 1'."""
    from types import SimpleNamespace

    from hddbench.tasks.sweep.plots import model_ticks

    cases = [SimpleNamespace(model=m, loop_gain=g, parameters={"fn": fn})
             for m, fn in ((1, 0.9), (2, 1.0), (3, 1.1)) for g in (0.9, 1.0, 1.1)]
    table = SimpleNamespace(cases=cases)
    assert model_ticks(table) == ([1, 2, 3], ["fn 0.9", "fn 1", "fn 1.1"])
    cases[0].parameters = {"fn": 0.95}  # model 1 is no longer one value: no names
    assert model_ticks(table) == (None, [])
